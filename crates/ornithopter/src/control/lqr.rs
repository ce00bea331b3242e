//! Linear-quadratic regulators about a trim point, flown on the nonlinear model.
//!
//! The design works on the deviation from the trim in the coordinates of a
//! [`ControlStates`] selection and on the duty deviation in percent; the controller
//! adds the trim duty back and saturates the command to the physical range.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use thiserror::Error;

use crate::analysis::riccati::solve_care;

use crate::analysis::riccati::solve_dare;

use crate::analysis::riccati::RiccatiError;

use crate::analysis::linear::discretize;
use crate::analysis::linear::ControlStates;
use crate::analysis::linear::LinearModel;
use crate::analysis::linear::LinearSystem;
use crate::analysis::riccati::RiccatiSolution;
use crate::control::ControlError;
use crate::control::Controller;
use crate::models::sagittal::SagittalState;

/// Errors of a controller design.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DesignError {
    /// The weights or limits are invalid.
    #[error("invalid design setting: {0}")]
    InvalidSetting(String),
    /// The Riccati equation has no stabilising solution.
    #[error(transparent)]
    Riccati(#[from] RiccatiError),
}

/// Quadratic weights of the regulator: `sum q_i dx_i^2 + r du^2`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LqrWeights {
    /// State weights, one per state of the [`ControlStates`] selection, in its order
    /// (units: 1 / (state unit)^2).
    pub q_diag: Vec<f64>,
    /// Weight of the duty deviation, 1/%^2.
    pub r_per_pct2: f64,
}

impl LqrWeights {
    /// Bryson's rule: each state weighted by one over the square of its acceptable
    /// deviation. Defaults: u and w 0.1 m/s, theta 10 degrees, Q 1 rad/s, z 0.05 m, duty
    /// 15 %. The altitude weight dominates on purpose: holding height is the task the
    /// report's earlier robots were flown for.
    pub fn bryson(states: ControlStates) -> Self {
        let max_dev = |i: usize| match i {
            2 | 3 => 0.1,
            4 => 10f64.to_radians(),
            5 => 1.0,
            1 => 0.05,
            _ => 1.0,
        };
        Self {
            q_diag: states
                .indices()
                .iter()
                .map(|&i| 1.0 / (max_dev(i) * max_dev(i)))
                .collect(),
            r_per_pct2: 1.0 / (15.0 * 15.0),
        }
    }

    fn matrices(&self, n: usize) -> Result<(DMatrix<f64>, DMatrix<f64>), DesignError> {
        if self.q_diag.len() != n {
            return Err(DesignError::InvalidSetting(format!(
                "{} state weights given for {n} states",
                self.q_diag.len()
            )));
        }
        if self.q_diag.iter().any(|q| !(q.is_finite() && *q >= 0.0)) {
            return Err(DesignError::InvalidSetting(
                "state weights must be finite and non-negative".into(),
            ));
        }
        if !(self.r_per_pct2.is_finite() && self.r_per_pct2 > 0.0) {
            return Err(DesignError::InvalidSetting(
                "the duty weight must be a positive number".into(),
            ));
        }
        Ok((
            DMatrix::from_diagonal(&DVector::from_vec(self.q_diag.clone())),
            DMatrix::from_element(1, 1, self.r_per_pct2),
        ))
    }
}

/// Continuous-time design, or discrete-time at the controller's sample period.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum LqrKind {
    /// Continuous Riccati equation; the gain is applied at whatever rate the simulator
    /// calls the controller.
    Continuous,
    /// Discrete Riccati equation of the zero-order-hold model at `period_s`.
    Discrete {
        /// Sample period, s.
        period_s: f64,
    },
}

/// The LQR of any body's linear model ([`LinearSystem`], from
/// [`crate::analysis::linear::Linearize`]) over the states and inputs selected by index:
/// the Riccati solution with gain `K` (`du = -K dx`) and the closed-loop eigenvalues.
/// The sagittal [`LqrDesign`] is this on equation 1.1's linear model; the 3-D body's
/// linear model designs the same way.
pub fn design_lqr(
    sys: &LinearSystem,
    states: &[usize],
    inputs: &[usize],
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    kind: LqrKind,
) -> Result<RiccatiSolution, DesignError> {
    let (n, m) = (sys.a.nrows(), sys.b.ncols());
    if let Some(&i) = states.iter().find(|&&i| i >= n) {
        return Err(DesignError::InvalidSetting(format!(
            "state index {i} is outside the model's {n} states"
        )));
    }
    if let Some(&i) = inputs.iter().find(|&&i| i >= m) {
        return Err(DesignError::InvalidSetting(format!(
            "input index {i} is outside the model's {m} inputs"
        )));
    }
    let (a, b) = sys.select(states, inputs);
    Ok(match kind {
        LqrKind::Continuous => solve_care(&a, &b, q, r)?,
        LqrKind::Discrete { period_s } => {
            if !(period_s.is_finite() && period_s > 0.0) {
                return Err(DesignError::InvalidSetting(format!(
                    "the sample period must be positive, got {period_s}"
                )));
            }
            let (ad, bd) = discretize(&a, &b, period_s);
            solve_dare(&ad, &bd, q, r)?
        }
    })
}

/// A designed regulator.
#[derive(Debug, Clone, PartialEq)]
pub struct LqrDesign {
    /// The linear model it was designed on.
    pub model: LinearModel,
    /// The states fed back.
    pub states: ControlStates,
    /// Continuous or discrete design.
    pub kind: LqrKind,
    /// Gain, percent per state unit: `du = -K dx`.
    pub k: Vec<f64>,
    /// The Riccati solution (X, residual, closed-loop eigenvalues of the linear model).
    pub riccati: RiccatiSolution,
}

impl LqrDesign {
    /// Designs an LQR on `model` over `states` with `weights`.
    pub fn new(
        model: &LinearModel,
        states: ControlStates,
        weights: &LqrWeights,
        kind: LqrKind,
    ) -> Result<Self, DesignError> {
        model
            .check_states(states)
            .map_err(DesignError::InvalidSetting)?;
        let (q, r) = weights.matrices(states.len())?;
        let riccati = design_lqr(&model.system(), states.indices(), &[0], &q, &r, kind)?;
        Ok(Self {
            model: model.clone(),
            states,
            kind,
            k: riccati.k.iter().copied().collect(),
            riccati,
        })
    }

    /// Closed-loop eigenvalues of the linear model as continuous-time rates `(re, im)`,
    /// 1/s (a discrete design's are mapped through `ln(z) / T`).
    pub fn closed_loop_rates(&self) -> Vec<(f64, f64)> {
        match self.kind {
            LqrKind::Continuous => self.riccati.closed_loop.clone(),
            LqrKind::Discrete { period_s } => self
                .riccati
                .closed_loop
                .iter()
                .map(|&(re, im)| {
                    let z = nalgebra::Complex::new(re, im).ln() / period_s;
                    (z.re, z.im)
                })
                .collect(),
        }
    }
}

/// The LQR as a controller of the nonlinear simulation.
#[derive(Debug, Clone, PartialEq)]
pub struct LqrController {
    /// The design.
    pub design: LqrDesign,
    /// Altitude set-point, m (used only when the states include z).
    pub target_z_m: f64,
    /// Lower duty limit, percent. Default 0 (physical).
    pub duty_min_pct: f64,
    /// Upper duty limit, percent. Default 100 (physical).
    pub duty_max_pct: f64,
    /// Sample period, s: the output is held between samples. Default: the discrete
    /// design's period, or 0 (every call) for a continuous design.
    pub period_s: f64,
    last: Option<(f64, f64)>,
}

impl LqrController {
    /// A controller from a design, saturating to the physical range 0 to 100 %.
    pub fn new(design: LqrDesign, target_z_m: f64) -> Self {
        let period_s = match design.kind {
            LqrKind::Continuous => 0.0,
            LqrKind::Discrete { period_s } => period_s,
        };
        Self {
            design,
            target_z_m,
            duty_min_pct: 0.0,
            duty_max_pct: 100.0,
            period_s,
            last: None,
        }
    }

    /// The unsaturated command at `s`, percent.
    pub fn raw_command_pct(&self, s: &SagittalState) -> f64 {
        let d = &self.design;
        let dx = d.model.deviation(d.states, s, self.target_z_m);
        d.model.trim.duty_pct - d.k.iter().zip(&dx).map(|(k, x)| k * x).sum::<f64>()
    }
}

impl Controller for LqrController {
    fn duty_pct(&mut self, t_s: f64, s: &SagittalState) -> Result<f64, ControlError> {
        if let Some((t0, held)) = self.last {
            if t_s < t0 + self.period_s - 1e-9 {
                return Ok(held);
            }
        }
        let out = self
            .raw_command_pct(s)
            .clamp(self.duty_min_pct, self.duty_max_pct);
        if !out.is_finite() {
            return Err(ControlError::Failed {
                t_s,
                reason: "LQR command is not finite".into(),
            });
        }
        self.last = Some((t_s, out));
        Ok(out)
    }
}
