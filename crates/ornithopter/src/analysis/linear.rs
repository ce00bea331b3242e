//! Linear models of equation 1.1 about a trim point, by exact differentiation of the
//! interpolated aerodynamic model.
//!
//! The state derivative depends on the aerodynamic forces through the look-up
//! coordinates (duty, alpha, V) with `alpha = atan2(w, u)` and `V = |(u, w)|`, so
//!
//! ```text
//! dF/du = F_alpha * (-w / V^2) + F_V * (u / V)
//! dF/dw = F_alpha * ( u / V^2) + F_V * (w / V)
//! ```
//!
//! where `F_alpha`, `F_V` and `F_duty` are the exact derivatives of the table's
//! interpolant ([`crate::models::aero::Table3::lookup_with_gradient`]). The rest of equation 1.1
//! is differentiated by hand below. A multilinear table has kinks on its cell faces; a
//! trim point lying on one gets the mean of the two one-sided slopes along that axis
//! (what a central difference would see) and is flagged in [`LinearModel::kinks`].

use nalgebra::{DMatrix, Matrix6, Vector6};
use serde::Serialize;

use crate::models::aero::ForceGradient;

use crate::analysis::trim::modes_of;
use crate::analysis::trim::Mode;
use crate::analysis::trim::TrimPoint;
use crate::analysis::trim::Trimmable;
use crate::models::aero::Interpolation;
use crate::models::sagittal::AeroForces;
use crate::models::sagittal::SagittalState;
use crate::models::Vehicle;

/// Names of the six states in the order of the matrices, with units.
pub const STATE_NAMES: [&str; 6] = ["x_m", "z_m", "u_mps", "w_mps", "theta_rad", "q_radps"];

/// Indices of the states a controller regulates (into [`STATE_NAMES`]).
///
/// `x` never feeds back and is never part of a control model; `z` only enters through
/// the altitude integrator `z' = u sin(theta) - w cos(theta)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ControlStates {
    /// `(u, w, theta, Q)`: speed and attitude only (altitude free).
    Attitude,
    /// `(u, w, theta, Q, z)`: attitude plus altitude.
    AttitudeAltitude,
}

impl ControlStates {
    /// Indices into the full state `[x, z, u, w, theta, Q]`.
    pub fn indices(self) -> &'static [usize] {
        match self {
            ControlStates::Attitude => &[2, 3, 4, 5],
            ControlStates::AttitudeAltitude => &[2, 3, 4, 5, 1],
        }
    }

    /// Number of states.
    pub fn len(self) -> usize {
        self.indices().len()
    }

    /// Never empty.
    pub fn is_empty(self) -> bool {
        false
    }

    /// The states' names with units.
    pub fn names(self) -> Vec<&'static str> {
        self.indices().iter().map(|&i| STATE_NAMES[i]).collect()
    }
}

/// Exact Jacobians `A = df/dx` (6 x 6) and `B = df/d duty` (6 x 1, per percent) of
/// equation 1.1 at `state` and `duty_pct`, and the look-up's out-of-grid flags.
///
/// Along an axis on which the point sits on a node of a multilinear table the slope is
/// the mean of the two one-sided ones (see the module documentation).
pub fn jacobians(
    v: &Vehicle,
    duty_pct: f64,
    state: &SagittalState,
) -> (Matrix6<f64>, Vector6<f64>, u8) {
    let (aoa, speed) = (state.aoa_rad(), state.airspeed_mps());
    let (_, g, outside) = smooth_gradient(v, duty_pct, aoa, speed);
    let (u, w, th, q) = (state.u_mps, state.w_mps, state.theta_rad, state.q_radps);
    let (st, ct) = th.sin_cos();
    let body = &v.body;
    let (m, iyy, gr, cq) = (
        body.mass_kg,
        body.iyy_kgm2,
        body.gravity_mps2,
        body.pitch_damping_per_s,
    );
    // Chain rule through alpha = atan2(w, u) and V = |(u, w)|. At V = 0 the angle of
    // attack is undefined; no trim exists there, so a zero slope is as good as any.
    let v2 = (u * u + w * w).max(1e-300);
    let vv = v2.sqrt();
    let (da_du, da_dw) = (-w / v2, u / v2);
    let (dv_du, dv_dw) = (u / vv, w / vv);
    let d = |f: fn(&AeroForces) -> f64| {
        (
            f(&g.d_aoa) * da_du + f(&g.d_airspeed) * dv_du,
            f(&g.d_aoa) * da_dw + f(&g.d_airspeed) * dv_dw,
            f(&g.d_duty),
        )
    };
    let (t_u, t_w, t_d) = d(|f| f.thrust_n);
    let (l_u, l_w, l_d) = d(|f| f.lift_n);
    let (m_u, m_w, m_d) = d(|f| f.moment_nm);
    let mut a = Matrix6::zeros();
    // x' = u cos(theta) + w sin(theta)
    a[(0, 2)] = ct;
    a[(0, 3)] = st;
    a[(0, 4)] = -u * st + w * ct;
    // z' = u sin(theta) - w cos(theta)
    a[(1, 2)] = st;
    a[(1, 3)] = -ct;
    a[(1, 4)] = u * ct + w * st;
    // u' = -w Q + T / m - g sin(theta)
    a[(2, 2)] = t_u / m;
    a[(2, 3)] = -q + t_w / m;
    a[(2, 4)] = -gr * ct;
    a[(2, 5)] = -w;
    // w' = u Q - L / m + g cos(theta)
    a[(3, 2)] = q - l_u / m;
    a[(3, 3)] = -l_w / m;
    a[(3, 4)] = -gr * st;
    a[(3, 5)] = u;
    // theta' = Q
    a[(4, 5)] = 1.0;
    // Q' = M / Iyy - c_q Q
    a[(5, 2)] = m_u / iyy;
    a[(5, 3)] = m_w / iyy;
    a[(5, 5)] = -cq;
    let b = Vector6::new(0.0, 0.0, t_d / m, -l_d / m, 0.0, m_d / iyy);
    (a, b, outside)
}

/// The axes (0 duty, 1 angle of attack, 2 airspeed) on which `x` lies on a node of a
/// multilinear table, strictly inside the axis.
fn kink_axes(v: &Vehicle, x: [f64; 3]) -> [bool; 3] {
    let t = v.aero.table();
    let mut out = [false; 3];
    if t.interpolation() != Interpolation::Linear {
        return out;
    }
    for (k, ax) in t.axes().iter().enumerate() {
        let n = ax.nodes();
        let tol = 1e-9 * (ax.max() - ax.min());
        out[k] = n[1..n.len() - 1]
            .iter()
            .any(|&node| (node - x[k]).abs() <= tol);
    }
    out
}

fn smooth_gradient(
    v: &Vehicle,
    duty_pct: f64,
    aoa_rad: f64,
    airspeed_mps: f64,
) -> (AeroForces, ForceGradient, u8) {
    let x = [duty_pct, aoa_rad, airspeed_mps];
    let (f, mut g, outside) = v.aero.forces_with_gradient(duty_pct, aoa_rad, airspeed_mps);
    let kinks = kink_axes(v, x);
    for (k, &on_node) in kinks.iter().enumerate() {
        if !on_node {
            continue;
        }
        let axes = v.aero.table().axes();
        let eps = 1e-9 * (axes[k].max() - axes[k].min());
        let side = |s: f64| {
            let mut y = x;
            y[k] += s * eps;
            let (_, gs, _) = v.aero.forces_with_gradient(y[0], y[1], y[2]);
            match k {
                0 => gs.d_duty,
                1 => gs.d_aoa,
                _ => gs.d_airspeed,
            }
        };
        let (lo, hi) = (side(-1.0), side(1.0));
        let mean = AeroForces {
            thrust_n: 0.5 * (lo.thrust_n + hi.thrust_n),
            lift_n: 0.5 * (lo.lift_n + hi.lift_n),
            moment_nm: 0.5 * (lo.moment_nm + hi.moment_nm),
        };
        match k {
            0 => g.d_duty = mean,
            1 => g.d_aoa = mean,
            _ => g.d_airspeed = mean,
        }
    }
    (f, g, outside)
}

/// The linearisation of equation 1.1 about a trim point.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearModel {
    /// The trim point (state and duty) linearised about.
    pub trim: TrimPoint,
    /// State matrix over `[x, z, u, w, theta, Q]` (SI units, 1/s and the like).
    pub a: Matrix6<f64>,
    /// Input matrix: derivative of each state's rate per percent of duty cycle.
    pub b: Vector6<f64>,
    /// Modes of the (u, w, theta, Q) block, least stable first.
    pub modes: Vec<Mode>,
    /// Every mode decays: the trim is passively stable.
    pub passively_stable: bool,
    /// Axes (`duty_pct`, `aoa_rad`, `airspeed_mps`) on which the trim lies on a node of a
    /// multilinear table: the slope along them is the mean of the one-sided slopes.
    pub kinks: Vec<&'static str>,
    /// The trim's look-up lies outside the grid on some axis (derivatives along a
    /// clamped axis are then zero).
    pub out_of_grid: bool,
}

impl LinearModel {
    /// Linearises equation 1.1 about `trim`.
    pub fn about(v: &Vehicle, trim: &TrimPoint) -> Self {
        let (a, b, outside) = jacobians(v, trim.duty_pct, &trim.state());
        let modes = modes_of(&a);
        let passively_stable = modes.iter().all(|m| m.re_per_s < 0.0);
        let names = ["duty_pct", "aoa_rad", "airspeed_mps"];
        let kinks = kink_axes(v, [trim.duty_pct, trim.aoa_rad, trim.airspeed_mps])
            .iter()
            .zip(names)
            .filter_map(|(&k, n)| k.then_some(n))
            .collect();
        Self {
            trim: trim.clone(),
            a,
            b,
            modes,
            passively_stable,
            kinks,
            out_of_grid: outside != 0,
        }
    }

    /// The same model as a [`LinearSystem`] (states [`STATE_NAMES`], input the duty).
    pub fn system(&self) -> LinearSystem {
        LinearSystem {
            a: DMatrix::from_fn(6, 6, |r, c| self.a[(r, c)]),
            b: DMatrix::from_fn(6, 1, |r, _| self.b[r]),
            state_names: STATE_NAMES.to_vec(),
            input_names: vec!["duty_pct"],
        }
    }

    /// Checks that `states` can be regulated about this trim: the altitude only about a
    /// level one (at a climb or descent z drifts at the trim itself, so holding it is not
    /// an equilibrium of the linear model).
    pub fn check_states(&self, states: ControlStates) -> Result<(), String> {
        let g = self.trim.flight_path_rad;
        if states == ControlStates::AttitudeAltitude && g.abs() > 1e-6 {
            return Err(format!(
                "altitude can only be held about a level trim; this trim climbs at {:.3} deg (use the (u, w, theta, Q) states, or trim at a flight-path angle of 0)",
                g.to_degrees()
            ));
        }
        Ok(())
    }

    /// `(A, B)` restricted to `states` (rows and columns in the order of
    /// [`ControlStates::indices`]).
    pub fn reduced(&self, states: ControlStates) -> (DMatrix<f64>, DMatrix<f64>) {
        let idx = states.indices();
        let n = idx.len();
        let a = DMatrix::from_fn(n, n, |r, c| self.a[(idx[r], idx[c])]);
        let b = DMatrix::from_fn(n, 1, |r, _| self.b[idx[r]]);
        (a, b)
    }

    /// The deviation of `s` from the trim in the coordinates of `states`, with the
    /// altitude measured from `z_ref_m`.
    pub fn deviation(&self, states: ControlStates, s: &SagittalState, z_ref_m: f64) -> Vec<f64> {
        let t = &self.trim;
        let full = [
            s.x_m,
            s.z_m - z_ref_m,
            s.u_mps - t.u_mps,
            s.w_mps - t.w_mps,
            s.theta_rad - t.pitch_rad,
            s.q_radps,
        ];
        states.indices().iter().map(|&i| full[i]).collect()
    }
}

/// Zero-order-hold discretisation of `x' = A x + B u` over `dt_s`: the exponential of the
/// augmented matrix `[[A, B], [0, 0]] dt` holds `Ad` and `Bd` in its top rows.
pub fn discretize(a: &DMatrix<f64>, b: &DMatrix<f64>, dt_s: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let (n, m) = (a.nrows(), b.ncols());
    let mut aug = DMatrix::zeros(n + m, n + m);
    aug.view_mut((0, 0), (n, n)).copy_from(&(a * dt_s));
    aug.view_mut((0, n), (n, m)).copy_from(&(b * dt_s));
    let e = aug.exp();
    (
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, m)).into_owned(),
    )
}

/// A linear model of any body about one of its trims, `x' = A x + B u`, in the body's
/// own coordinates (for the 3-D body: the tangent coordinates of its attitude), with the
/// name and unit of every state and input. This is what controller design takes, for
/// either body.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearSystem {
    /// State matrix, n x n.
    pub a: DMatrix<f64>,
    /// Input matrix, n x m.
    pub b: DMatrix<f64>,
    /// Names of the n states, with units.
    pub state_names: Vec<&'static str>,
    /// Names of the m inputs, with units.
    pub input_names: Vec<&'static str>,
}

impl LinearSystem {
    /// `(A, B)` restricted to the given states (rows and columns) and inputs (columns).
    pub fn select(&self, states: &[usize], inputs: &[usize]) -> (DMatrix<f64>, DMatrix<f64>) {
        let a = DMatrix::from_fn(states.len(), states.len(), |r, c| {
            self.a[(states[r], states[c])]
        });
        let b = DMatrix::from_fn(states.len(), inputs.len(), |r, c| {
            self.b[(states[r], inputs[c])]
        });
        (a, b)
    }

    /// Eigenvalues `(re, im)` of `A` restricted to `states`, 1/s.
    pub fn eigenvalues(&self, states: &[usize]) -> Vec<(f64, f64)> {
        let (a, _) = self.select(states, &[]);
        a.complex_eigenvalues()
            .iter()
            .map(|l| (l.re, l.im))
            .collect()
    }
}

/// A body that can be linearised about its trims: the one interface controller design
/// uses, implemented by the sagittal [`Vehicle`] (exactly, from the table's gradient) and
/// by the 3-D body ([`crate::analysis::trim3d`], by central differences in the tangent
/// coordinates of its attitude).
pub trait Linearize<const N: usize>: Trimmable<N> {
    /// The linear model about `trim`.
    fn linear_system(&self, trim: &Self::Trim) -> LinearSystem;
}

impl Linearize<6> for Vehicle {
    fn linear_system(&self, trim: &TrimPoint) -> LinearSystem {
        LinearModel::about(self, trim).system()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::trim::linearize;
    use crate::analysis::trim::solve_trim;

    fn h2bird() -> Vehicle {
        let p =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/h2bird/model.toml");
        let m = crate::pipeline::load_model(&p).unwrap();
        Vehicle {
            body: m.body,
            aero: m.aero,
        }
    }

    #[test]
    fn val_exact_jacobians_match_finite_differences_at_trims_and_off_trim() {
        let v = h2bird();
        let mut states: Vec<(f64, SagittalState)> = [55.0, 85.0, 97.0]
            .iter()
            .map(|&d| (d, solve_trim(&v, d).unwrap().state()))
            .collect();
        // Off trim, with a pitch rate so the Q terms are exercised, inside cells.
        states.push((
            73.0,
            SagittalState::from_world_velocity(0.0, 0.3, 1.1, -0.2, 0.8, 0.4),
        ));
        for (d, s) in states {
            let (a, b, _) = jacobians(&v, d, &s);
            let (fa, fb) = linearize(&v, d, &s);
            for r in 0..6 {
                for c in 0..6 {
                    let tol = 1e-5 * fa[(r, c)].abs().max(1.0);
                    assert!(
                        (a[(r, c)] - fa[(r, c)]).abs() < tol,
                        "A[{r},{c}] at {d} %: exact {} fd {}",
                        a[(r, c)],
                        fa[(r, c)]
                    );
                }
                assert!(
                    (b[r] - fb[r]).abs() < 1e-5 * fb[r].abs().max(1e-3),
                    "B[{r}]"
                );
            }
        }
    }

    #[test]
    fn val_kink_on_a_duty_node_takes_the_mean_slope() {
        let v = h2bird();
        let t = solve_trim(&v, 70.0).unwrap();
        let lm = LinearModel::about(&v, &t);
        assert_eq!(lm.kinks, vec!["duty_pct"]);
        // Central differences straddle the node and see the mean slope too.
        let (_, fb) = linearize(&v, 70.0, &t.state());
        for r in 0..6 {
            assert!((lm.b[r] - fb[r]).abs() < 1e-5 * fb[r].abs().max(1e-3));
        }
    }

    #[test]
    fn val_zoh_of_a_double_integrator() {
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let (ad, bd) = discretize(&a, &b, 0.1);
        assert!((ad[(0, 1)] - 0.1).abs() < 1e-12 && (ad[(0, 0)] - 1.0).abs() < 1e-12);
        assert!((bd[(0, 0)] - 0.005).abs() < 1e-12 && (bd[(1, 0)] - 0.1).abs() < 1e-12);
    }

    #[test]
    fn val_trims_of_the_bundled_model_are_passively_stable() {
        let v = h2bird();
        let lm = LinearModel::about(&v, &solve_trim(&v, 85.0).unwrap());
        assert!(lm.passively_stable && !lm.out_of_grid && lm.kinks.is_empty());
        assert!(lm.modes.iter().any(|m| m.period_s.is_some()));
    }
}
