//! Trim: the equilibrium of equation 1.1 at a given duty cycle, and its linearised modes.
//!
//! At an equilibrium Q = 0 and u, w are constant, so equation 1.1 reduces to
//! `T = W sin(theta)`, `L = W cos(theta)`, `M = 0`: the aerodynamic force has the
//! magnitude of the weight and points straight up, and the moment vanishes. With
//! `theta = atan2(T, L)` this leaves two equations in (angle of attack, airspeed),
//! solved here by a scan of the table's range for candidates and Newton's method on each.

use nalgebra::{Matrix4, Matrix6, Vector6};
use serde::Serialize;
use thiserror::Error;

use crate::models::sagittal::AeroForces;

use crate::models::sagittal::SagittalState;
use crate::models::vehicle::VehicleModel;
use crate::models::Vehicle;

/// A linear mode of the (u, w, theta, Q) subsystem. (x and z never feed back, so they
/// add two zero eigenvalues that say nothing about stability and are left out.)
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Mode {
    /// Real part of the eigenvalue, 1/s (negative: decaying).
    pub re_per_s: f64,
    /// Imaginary part, rad/s (zero for a real mode).
    pub im_radps: f64,
    /// Damping ratio `-re / |lambda|`.
    pub damping_ratio: f64,
    /// Period of an oscillatory mode, s; `None` for a real mode.
    pub period_s: Option<f64>,
}

/// An equilibrium of the sagittal model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrimPoint {
    /// Duty cycle, percent.
    pub duty_pct: f64,
    /// Airspeed, m/s.
    pub airspeed_mps: f64,
    /// Angle of attack, rad.
    pub aoa_rad: f64,
    /// Pitch, rad.
    pub pitch_rad: f64,
    /// Flight-path angle (climb positive), rad.
    pub flight_path_rad: f64,
    /// Body-x velocity, m/s.
    pub u_mps: f64,
    /// Body-z velocity, m/s.
    pub w_mps: f64,
    /// Forces and moment at the point.
    pub forces: AeroForces,
    /// Largest normalised residual of the three equilibrium equations at the solution.
    pub residual: f64,
    /// Modes of the linearisation, least stable first.
    pub modes: Vec<Mode>,
    /// All modes decay: the point is passively stable.
    pub passively_stable: bool,
}

impl TrimPoint {
    /// The trim as a state at the origin.
    pub fn state(&self) -> SagittalState {
        SagittalState {
            x_m: 0.0,
            z_m: 0.0,
            u_mps: self.u_mps,
            w_mps: self.w_mps,
            theta_rad: self.pitch_rad,
            q_radps: 0.0,
        }
    }
}

/// Errors of the trim solver.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum TrimError {
    /// No equilibrium inside the model's grid.
    #[error("no equilibrium at {duty_pct} % duty inside the model grid: {reason}")]
    NoEquilibrium {
        /// Duty cycle, percent.
        duty_pct: f64,
        /// Why (e.g. the force never reaches the weight).
        reason: String,
    },
}

/// Normalised equilibrium residuals at (aoa, airspeed): force magnitude minus weight
/// over the weight, and moment over (weight x 1 cm).
fn residual(
    v: &Vehicle,
    duty_pct: f64,
    aoa_rad: f64,
    airspeed_mps: f64,
) -> ([f64; 2], AeroForces, u8) {
    let (f, outside) = v.aero.forces(duty_pct, aoa_rad, airspeed_mps);
    let w = v.body.weight_n();
    (
        [
            (f.thrust_n.hypot(f.lift_n) - w) / w,
            f.moment_nm / (w * 0.01),
        ],
        f,
        outside,
    )
}

/// Every equilibrium at `duty_pct` inside the grid, stable ones first, then by airspeed.
pub fn find_equilibria(v: &Vehicle, duty_pct: f64) -> Vec<TrimPoint> {
    let axes = v.aero.table().axes();
    let (a_lo, a_hi) = (axes[1].min(), axes[1].max());
    let (v_lo, v_hi) = (axes[2].min().max(0.02), axes[2].max());
    let na = 161;
    let nv = 60;
    let mut norm = vec![0.0; na * nv];
    let at = |i: usize, j: usize| {
        (
            a_lo + (a_hi - a_lo) * i as f64 / (na - 1) as f64,
            v_lo + (v_hi - v_lo) * j as f64 / (nv - 1) as f64,
        )
    };
    for i in 0..na {
        for j in 0..nv {
            let (a, s) = at(i, j);
            let (r, _, _) = residual(v, duty_pct, a, s);
            norm[i * nv + j] = r[0].hypot(r[1]);
        }
    }
    let mut found: Vec<TrimPoint> = Vec::new();
    for i in 0..na {
        for j in 0..nv {
            let c = norm[i * nv + j];
            if c > 0.3 {
                continue;
            }
            let mut is_min = true;
            for di in -1i64..=1 {
                for dj in -1i64..=1 {
                    let (ii, jj) = (i as i64 + di, j as i64 + dj);
                    if (di, dj) == (0, 0) || ii < 0 || jj < 0 || ii >= na as i64 || jj >= nv as i64
                    {
                        continue;
                    }
                    if norm[ii as usize * nv + jj as usize] < c {
                        is_min = false;
                    }
                }
            }
            if !is_min {
                continue;
            }
            let (a0, s0) = at(i, j);
            newton_into(&mut found, v, duty_pct, a0, s0);
        }
    }
    found.sort_by(|a, b| {
        b.passively_stable
            .cmp(&a.passively_stable)
            .then(b.airspeed_mps.total_cmp(&a.airspeed_mps))
    });
    found
}

/// The equilibrium at `duty_pct`: the passively stable one if there is one (the one a
/// long open-loop flight settles into), otherwise the first found.
///
/// A duty outside the model's duty axis is refused unless that axis extrapolates: under
/// `clamp` or `error` the model only repeats its edge values there, and an "equilibrium"
/// would be the edge's, not the duty's.
pub fn solve_trim(v: &Vehicle, duty_pct: f64) -> Result<TrimPoint, TrimError> {
    let duty_axis = &v.aero.table().axes()[0];
    let inside = duty_pct >= duty_axis.min() && duty_pct <= duty_axis.max();
    if !inside && duty_axis.policy() != crate::models::aero::OutOfGrid::Extrapolate {
        return Err(TrimError::NoEquilibrium {
            duty_pct,
            reason: format!(
                "the duty is outside the model's duty grid ({} to {} %) and the axis policy is `{}`, \
                 so the model only repeats its edge values there",
                duty_axis.min(),
                duty_axis.max(),
                duty_axis.policy().as_str()
            ),
        });
    }
    find_equilibria(v, duty_pct)
        .into_iter()
        .next()
        .ok_or_else(|| {
            let axes = v.aero.table().axes();
            let mut max_force = 0.0_f64;
            for &a in axes[1].nodes() {
                for &s in axes[2].nodes() {
                    let (f, _) = v.aero.forces(duty_pct, a, s);
                    max_force = max_force.max(f.thrust_n.hypot(f.lift_n));
                }
            }
            TrimError::NoEquilibrium {
                duty_pct,
                reason: format!(
                    "no (angle of attack, airspeed) in the grid balances weight {:.4} N with zero moment \
                     (largest aerodynamic force on the grid nodes {:.4} N)",
                    v.body.weight_n(),
                    max_force
                ),
            }
        })
}

/// [`solve_trim`] warm-started: Newton's method (the same iteration and convergence
/// criteria as the cold solver's, residual below 1e-12, or 1e-9 where no step improves
/// it) from each of `starts`, `(angle of attack rad, airspeed m/s)` pairs, typically the
/// equilibria ([`find_equilibria`]) of a nearby model such as the unperturbed one,
/// instead of the 161 x 60 scan of the grid that costs about 10,000 look-ups.
///
/// If a passively stable equilibrium is found this way it is returned (the fastest
/// stable one found, as the cold solver orders them); otherwise the answer is the cold
/// [`solve_trim`]'s, so a warm start never reports "no trim" or "unstable" on its own.
/// When the stable equilibria of `v` are the continuations of the starts this is the
/// cold solver's equilibrium to its tolerance (the last digits may differ, as Newton
/// converges from a different point); the uncertainty study's test checks that on
/// perturbed tables. It can differ from the cold answer only when the cold scan finds a
/// second, faster stable equilibrium that no start leads to; its `passively_stable`
/// then still agrees with the cold answer's.
pub fn solve_trim_warm(
    v: &Vehicle,
    duty_pct: f64,
    starts: &[(f64, f64)],
) -> Result<TrimPoint, TrimError> {
    let duty_axis = &v.aero.table().axes()[0];
    let inside = duty_pct >= duty_axis.min() && duty_pct <= duty_axis.max();
    if inside {
        let mut found: Vec<TrimPoint> = Vec::new();
        for &(a0, s0) in starts {
            newton_into(&mut found, v, duty_pct, a0, s0);
        }
        if let Some(best) = found
            .into_iter()
            .filter(|p| p.passively_stable)
            .max_by(|a, b| a.airspeed_mps.total_cmp(&b.airspeed_mps))
        {
            return Ok(best);
        }
    }
    solve_trim(v, duty_pct)
}

fn newton(v: &Vehicle, duty: f64, mut a: f64, mut s: f64) -> Option<(f64, f64)> {
    let axes = v.aero.table().axes();
    let inside = |a: f64, s: f64| {
        a >= axes[1].min() && a <= axes[1].max() && s >= axes[2].min() && s <= axes[2].max()
    };
    for _ in 0..60 {
        let (r, _, _) = residual(v, duty, a, s);
        let n0 = r[0].hypot(r[1]);
        if n0 < 1e-12 {
            return inside(a, s).then_some((a, s));
        }
        let (ha, hs) = (1e-6, 1e-6);
        let (ra, _, _) = residual(v, duty, a + ha, s);
        let (rs, _, _) = residual(v, duty, a, s + hs);
        let j = [
            [(ra[0] - r[0]) / ha, (rs[0] - r[0]) / hs],
            [(ra[1] - r[1]) / ha, (rs[1] - r[1]) / hs],
        ];
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        if det.abs() < 1e-14 {
            return None;
        }
        let da = (j[1][1] * r[0] - j[0][1] * r[1]) / det;
        let ds = (-j[1][0] * r[0] + j[0][0] * r[1]) / det;
        let mut lambda = 1.0;
        let mut improved = false;
        for _ in 0..30 {
            let (na, ns) = (a - lambda * da, s - lambda * ds);
            if na.is_finite() && ns.is_finite() && ns > 0.0 {
                let (rn, _, _) = residual(v, duty, na, ns);
                if rn[0].hypot(rn[1]) < n0 {
                    a = na;
                    s = ns;
                    improved = true;
                    break;
                }
            }
            lambda *= 0.5;
        }
        if !improved {
            return (n0 < 1e-9 && inside(a, s)).then_some((a, s));
        }
    }
    let (r, _, _) = residual(v, duty, a, s);
    (r[0].hypot(r[1]) < 1e-9 && inside(a, s)).then_some((a, s))
}

/// Newton from `(a0, s0)`; a converged equilibrium not already in `found` (within 1e-6
/// in angle of attack and airspeed) is added to it.
fn newton_into(found: &mut Vec<TrimPoint>, v: &Vehicle, duty_pct: f64, a0: f64, s0: f64) {
    if let Some((a, s)) = newton(v, duty_pct, a0, s0) {
        let dup = found
            .iter()
            .any(|p| (p.aoa_rad - a).abs() < 1e-6 && (p.airspeed_mps - s).abs() < 1e-6);
        if !dup {
            found.push(build_point(v, duty_pct, a, s));
        }
    }
}

fn build_point(v: &Vehicle, duty_pct: f64, aoa_rad: f64, airspeed_mps: f64) -> TrimPoint {
    let (r, f, _) = residual(v, duty_pct, aoa_rad, airspeed_mps);
    let pitch_rad = f.thrust_n.atan2(f.lift_n);
    let (u_mps, w_mps) = (airspeed_mps * aoa_rad.cos(), airspeed_mps * aoa_rad.sin());
    let state = SagittalState {
        x_m: 0.0,
        z_m: 0.0,
        u_mps,
        w_mps,
        theta_rad: pitch_rad,
        q_radps: 0.0,
    };
    let (a, _) = linearize(v, duty_pct, &state);
    let modes = modes_of(&a);
    let passively_stable = modes.iter().all(|m| m.re_per_s < 0.0);
    TrimPoint {
        duty_pct,
        airspeed_mps,
        aoa_rad,
        pitch_rad,
        flight_path_rad: pitch_rad - aoa_rad,
        u_mps,
        w_mps,
        forces: f,
        residual: r[0].abs().max(r[1].abs()),
        modes,
        passively_stable,
    }
}

/// Jacobians `A = df/dx` (6 x 6) and `B = df/d duty` (per percent) of equation 1.1 at
/// `state`, by central differences of the interpolated model.
pub fn linearize(
    v: &Vehicle,
    duty_pct: f64,
    state: &SagittalState,
) -> (Matrix6<f64>, Vector6<f64>) {
    let x0 = state.to_array();
    let mut a = Matrix6::zeros();
    for k in 0..6 {
        let h = 1e-6 * x0[k].abs().max(1.0);
        let mut xp = x0;
        let mut xm = x0;
        xp[k] += h;
        xm[k] -= h;
        let (fp, _, _) = v.derivative(duty_pct, &xp);
        let (fm, _, _) = v.derivative(duty_pct, &xm);
        for r in 0..6 {
            a[(r, k)] = (fp[r] - fm[r]) / (2.0 * h);
        }
    }
    let hd = 1e-4;
    let (fp, _, _) = v.derivative(duty_pct + hd, &x0);
    let (fm, _, _) = v.derivative(duty_pct - hd, &x0);
    let b = Vector6::from_fn(|r, _| (fp[r] - fm[r]) / (2.0 * hd));
    (a, b)
}

/// The modes of the (u, w, theta, Q) block of a 6 x 6 state matrix, least stable first.
pub fn modes_of(a: &Matrix6<f64>) -> Vec<Mode> {
    let sub = Matrix4::from_fn(|r, c| a[(r + 2, c + 2)]);
    let mut modes: Vec<Mode> = sub
        .complex_eigenvalues()
        .iter()
        .filter(|l| l.im >= 0.0)
        .map(|l| {
            let mag = l.re.hypot(l.im);
            Mode {
                re_per_s: l.re,
                im_radps: l.im,
                damping_ratio: if mag > 0.0 { -l.re / mag } else { 0.0 },
                period_s: (l.im > 1e-9).then(|| 2.0 * std::f64::consts::PI / l.im),
            }
        })
        .collect();
    modes.sort_by(|a, b| b.re_per_s.total_cmp(&a.re_per_s));
    modes
}

/// A body whose equilibria can be solved for: with [`crate::analysis::linear::Linearize`],
/// what generic code needs to trim a body, linearise it there and design its controller,
/// for either body.
pub trait Trimmable<const N: usize>: VehicleModel<N> {
    /// What fixes the trim (the sagittal body: the duty cycle, percent).
    type Spec;
    /// The trim point.
    type Trim;
    /// Why there is none.
    type Error: std::error::Error;
    /// Solves for the trim.
    fn solve_trim(&self, spec: &Self::Spec) -> Result<Self::Trim, Self::Error>;
    /// The trim's state.
    fn trim_state(trim: &Self::Trim) -> Self::State;
    /// The inputs that hold it.
    fn trim_input(&self, trim: &Self::Trim) -> Self::Input;
}

impl Trimmable<6> for Vehicle {
    type Spec = f64;
    type Trim = TrimPoint;
    type Error = TrimError;
    fn solve_trim(&self, duty_pct: &f64) -> Result<TrimPoint, TrimError> {
        solve_trim(self, *duty_pct)
    }
    fn trim_state(trim: &TrimPoint) -> SagittalState {
        trim.state()
    }
    fn trim_input(&self, trim: &TrimPoint) -> f64 {
        trim.duty_pct
    }
}
