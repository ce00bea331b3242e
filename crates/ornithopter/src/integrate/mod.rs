//! Numerical integration of ordinary differential equations.
//!
//! One enum, [`Integrator`], selects the method; each method is defined by its Butcher
//! tableau ([`ButcherTableau`]) so that adding a method means adding a table, not a
//! new stepping loop. The state is a fixed-size array: the models here have 1 to 6
//! states and a stack array keeps the inner loop free of allocation.

use thiserror::Error;

/// Errors from an integration.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum IntegrateError {
    /// The state became NaN or infinite.
    #[error("state became non-finite at t = {t_s} s")]
    NonFinite {
        /// Time at which the non-finite value appeared, s.
        t_s: f64,
    },
    /// The adaptive step size fell below its floor.
    #[error("adaptive step fell below {min_step_s} s at t = {t_s} s (stiff or divergent)")]
    StepTooSmall {
        /// Time of the failure, s.
        t_s: f64,
        /// The floor, s.
        min_step_s: f64,
    },
    /// A configuration value is out of its range.
    #[error("invalid integrator setting: {0}")]
    InvalidSetting(String),
}

/// An explicit Runge-Kutta method as a Butcher tableau.
///
/// `a` is stored row-major as the strictly lower triangle (row `i` holds `i` entries).
/// `b_low` is present for embedded pairs and gives the lower-order solution used for
/// the error estimate.
#[derive(Debug, Clone, Copy)]
pub struct ButcherTableau {
    /// Stage times as fractions of the step.
    pub c: &'static [f64],
    /// Lower-triangular stage coefficients, row by row.
    pub a: &'static [&'static [f64]],
    /// Weights of the propagated solution.
    pub b: &'static [f64],
    /// Weights of the embedded solution, if the method is adaptive.
    pub b_low: Option<&'static [f64]>,
    /// Order of the propagated solution.
    pub order: u32,
}

/// Classic fourth-order Runge-Kutta.
pub const RK4: ButcherTableau = ButcherTableau {
    c: &[0.0, 0.5, 0.5, 1.0],
    a: &[&[], &[0.5], &[0.0, 0.5], &[0.0, 0.0, 1.0]],
    b: &[1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0],
    b_low: None,
    order: 4,
};

/// Dormand-Prince 5(4), propagating the fifth-order solution.
pub const DORMAND_PRINCE_54: ButcherTableau = ButcherTableau {
    c: &[0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0],
    a: &[
        &[],
        &[1.0 / 5.0],
        &[3.0 / 40.0, 9.0 / 40.0],
        &[44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0],
        &[
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
        ],
        &[
            9017.0 / 3168.0,
            -355.0 / 33.0,
            46732.0 / 5247.0,
            49.0 / 176.0,
            -5103.0 / 18656.0,
        ],
        &[
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
        ],
    ],
    b: &[
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
        0.0,
    ],
    b_low: Some(&[
        5179.0 / 57600.0,
        0.0,
        7571.0 / 16695.0,
        393.0 / 640.0,
        -92097.0 / 339200.0,
        187.0 / 2100.0,
        1.0 / 40.0,
    ]),
    order: 5,
};

/// Which integrator a simulation uses.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "method", rename_all = "snake_case")]
pub enum Integrator {
    /// Fixed-step classic RK4.
    Rk4 {
        /// Step, s. Default 0.001 (the report's 1 kHz).
        step_s: f64,
    },
    /// Adaptive Dormand-Prince 5(4) with error control. Outputs are still produced on
    /// the fixed grid of the caller (the controller's sample time): the adaptive steps
    /// subdivide each sample interval.
    DormandPrince {
        /// Relative tolerance. Default 1e-8.
        rtol: f64,
        /// Absolute tolerance. Default 1e-10.
        atol: f64,
        /// Largest internal step, s. Default 0.01.
        max_step_s: f64,
    },
}

impl Default for Integrator {
    fn default() -> Self {
        Integrator::Rk4 { step_s: 1e-3 }
    }
}

impl Integrator {
    /// Fixed-step RK4 with the given step.
    pub fn rk4_with_fixed_step_s(step_s: f64) -> Self {
        Integrator::Rk4 { step_s }
    }

    /// Dormand-Prince with default tolerances.
    pub fn dormand_prince() -> Self {
        Integrator::DormandPrince {
            rtol: 1e-8,
            atol: 1e-10,
            max_step_s: 0.01,
        }
    }

    /// Checks the settings.
    pub fn validate(&self) -> Result<(), IntegrateError> {
        match *self {
            Integrator::Rk4 { step_s } => {
                if !(step_s.is_finite() && step_s > 0.0) {
                    return Err(IntegrateError::InvalidSetting(format!(
                        "RK4 step must be a positive number of seconds, got {step_s}"
                    )));
                }
            }
            Integrator::DormandPrince {
                rtol,
                atol,
                max_step_s,
            } => {
                if !(rtol > 0.0 && atol > 0.0 && max_step_s > 0.0) {
                    return Err(IntegrateError::InvalidSetting(
                        "Dormand-Prince tolerances and max step must be positive".into(),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The sample interval the simulation advances by between controller updates.
    pub fn sample_step_s(&self) -> f64 {
        match *self {
            Integrator::Rk4 { step_s } => step_s,
            Integrator::DormandPrince { .. } => 1e-3,
        }
    }

    /// Advances `y` from `t_s` by `h_s`, using one RK4 step or as many adaptive steps as
    /// the tolerance needs.
    pub fn advance<const N: usize, F>(
        &self,
        f: &mut F,
        t_s: f64,
        y: &[f64; N],
        h_s: f64,
    ) -> Result<[f64; N], IntegrateError>
    where
        F: FnMut(f64, &[f64; N]) -> [f64; N],
    {
        let out = match *self {
            Integrator::Rk4 { .. } => rk4_step(f, t_s, y, h_s),
            Integrator::DormandPrince {
                rtol,
                atol,
                max_step_s,
            } => dopri_advance(f, t_s, y, h_s, rtol, atol, max_step_s)?,
        };
        if out.iter().all(|v| v.is_finite()) {
            Ok(out)
        } else {
            Err(IntegrateError::NonFinite { t_s: t_s + h_s })
        }
    }
}

/// One step of an explicit tableau; returns the propagated solution and, for
/// embedded pairs, the error estimate (propagated minus embedded).
pub fn explicit_step<const N: usize, F>(
    tab: &ButcherTableau,
    f: &mut F,
    t_s: f64,
    y: &[f64; N],
    h_s: f64,
) -> ([f64; N], Option<[f64; N]>)
where
    F: FnMut(f64, &[f64; N]) -> [f64; N],
{
    let stages = tab.c.len();
    let mut k = [[0.0; N]; 7];
    debug_assert!(stages <= 7);
    for i in 0..stages {
        let mut yi = *y;
        for (j, &aij) in tab.a[i].iter().enumerate() {
            if aij != 0.0 {
                for n in 0..N {
                    yi[n] += h_s * aij * k[j][n];
                }
            }
        }
        k[i] = f(t_s + tab.c[i] * h_s, &yi);
    }
    let mut out = *y;
    for (i, &bi) in tab.b.iter().enumerate() {
        if bi != 0.0 {
            for n in 0..N {
                out[n] += h_s * bi * k[i][n];
            }
        }
    }
    let err = tab.b_low.map(|bl| {
        let mut e = [0.0; N];
        for i in 0..stages {
            let d = tab.b[i] - bl[i];
            if d != 0.0 {
                for n in 0..N {
                    e[n] += h_s * d * k[i][n];
                }
            }
        }
        e
    });
    (out, err)
}

/// One classic RK4 step, written out so the hot loop has no tableau indirection.
#[inline]
pub fn rk4_step<const N: usize, F>(f: &mut F, t_s: f64, y: &[f64; N], h_s: f64) -> [f64; N]
where
    F: FnMut(f64, &[f64; N]) -> [f64; N],
{
    let half = 0.5 * h_s;
    let k1 = f(t_s, y);
    let mut tmp = [0.0; N];
    for n in 0..N {
        tmp[n] = y[n] + half * k1[n];
    }
    let k2 = f(t_s + half, &tmp);
    for n in 0..N {
        tmp[n] = y[n] + half * k2[n];
    }
    let k3 = f(t_s + half, &tmp);
    for n in 0..N {
        tmp[n] = y[n] + h_s * k3[n];
    }
    let k4 = f(t_s + h_s, &tmp);
    let mut out = *y;
    let sixth = h_s / 6.0;
    for n in 0..N {
        out[n] += sixth * (k1[n] + 2.0 * (k2[n] + k3[n]) + k4[n]);
    }
    out
}

fn dopri_advance<const N: usize, F>(
    f: &mut F,
    t0_s: f64,
    y0: &[f64; N],
    span_s: f64,
    rtol: f64,
    atol: f64,
    max_step_s: f64,
) -> Result<[f64; N], IntegrateError>
where
    F: FnMut(f64, &[f64; N]) -> [f64; N],
{
    let min_step_s = 1e-12_f64.max(span_s * 1e-9);
    let t_end = t0_s + span_s;
    let mut t = t0_s;
    let mut y = *y0;
    let mut h = span_s.min(max_step_s);
    while t < t_end - 1e-15 * t_end.abs().max(1.0) {
        h = h.min(t_end - t).min(max_step_s);
        let (yn, err) = explicit_step(&DORMAND_PRINCE_54, f, t, &y, h);
        let err = err.expect("Dormand-Prince has an embedded pair");
        let mut norm = 0.0_f64;
        for n in 0..N {
            let sc = atol + rtol * y[n].abs().max(yn[n].abs());
            norm = norm.max((err[n] / sc).abs());
        }
        if !norm.is_finite() {
            return Err(IntegrateError::NonFinite { t_s: t + h });
        }
        let factor = if norm == 0.0 {
            5.0
        } else {
            (0.9 * norm.powf(-0.2)).clamp(0.2, 5.0)
        };
        if norm <= 1.0 {
            t += h;
            y = yn;
            // The last step is cut to land on the interval end; its size says nothing
            // about stiffness, so the next step grows from the controller's estimate.
            h = (h * factor).max(min_step_s);
        } else {
            h *= factor;
            if h < min_step_s {
                return Err(IntegrateError::StepTooSmall { t_s: t, min_step_s });
            }
        }
    }
    Ok(y)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// y' = -y + sin t has a smooth exact solution; used for convergence orders.
    fn exact(t: f64) -> f64 {
        // y(0) = 1: y = 1.5 e^{-t} + (sin t - cos t)/2
        1.5 * (-t).exp() + 0.5 * (t.sin() - t.cos())
    }

    fn integrate_rk4(h: f64) -> f64 {
        let mut f = |t: f64, y: &[f64; 1]| [-y[0] + t.sin()];
        let mut y = [1.0];
        // At t = 2 the leading error term nearly cancels for this ODE, which hides the
        // order; t = 3 does not.
        let n = (3.0 / h).round() as usize;
        for i in 0..n {
            y = rk4_step(&mut f, i as f64 * h, &y, h);
        }
        y[0]
    }

    #[test]
    fn val_rk4_converges_at_fourth_order_on_smooth_linear_ode() {
        let e1 = (integrate_rk4(0.1) - exact(3.0)).abs();
        let e2 = (integrate_rk4(0.05) - exact(3.0)).abs();
        let e3 = (integrate_rk4(0.025) - exact(3.0)).abs();
        let p1 = (e1 / e2).log2();
        let p2 = (e2 / e3).log2();
        assert!((p1 - 4.0).abs() < 0.15, "observed order {p1}");
        assert!((p2 - 4.0).abs() < 0.15, "observed order {p2}");
    }

    #[test]
    fn val_tableau_rk4_matches_unrolled_rk4() {
        let mut f = |t: f64, y: &[f64; 2]| [y[1], -y[0] + 0.1 * t];
        let y0 = [0.3, -0.2];
        let (a, _) = explicit_step(&RK4, &mut f, 0.4, &y0, 0.01);
        let b = rk4_step(&mut f, 0.4, &y0, 0.01);
        for n in 0..2 {
            assert!((a[n] - b[n]).abs() < 1e-15);
        }
    }

    #[test]
    fn val_dormand_prince_meets_tolerance_on_harmonic_oscillator() {
        let integ = Integrator::dormand_prince();
        let mut f = |_t: f64, y: &[f64; 2]| [y[1], -y[0]];
        let y = integ.advance(&mut f, 0.0, &[1.0, 0.0], 10.0).unwrap();
        assert!((y[0] - 10f64.cos()).abs() < 1e-6, "{}", y[0]);
        assert!((y[1] + 10f64.sin()).abs() < 1e-6, "{}", y[1]);
    }

    #[test]
    fn regress_non_finite_state_is_an_error_not_a_value() {
        let integ = Integrator::default();
        let mut f = |_t: f64, y: &[f64; 1]| [1.0 / (y[0] - y[0])];
        assert!(matches!(
            integ.advance(&mut f, 0.0, &[1.0], 1e-3),
            Err(IntegrateError::NonFinite { .. })
        ));
    }
}
