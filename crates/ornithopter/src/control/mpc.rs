//! Linear model-predictive control with duty-cycle and rate limits, one quadratic
//! programme per control step, solved by Clarabel (an interior-point solver in pure
//! Rust).
//!
//! The prediction model is the zero-order-hold discretisation of the linearisation at
//! the controller's period. The programme is condensed: its unknowns are the `N` duty
//! deviations `du_0 .. du_{N-1}` of the horizon; the predicted states
//! `X = Phi x0 + Gamma U` are substituted into the cost
//! `sum_{k=1}^{N-1} x_k'Q x_k + x_N'P x_N + sum_k r du_k^2 + rho sum_k (du_k - du_{k-1})^2`,
//! with `P` the discrete Riccati solution (so a short horizon still ends on the
//! infinite-horizon cost-to-go). Constraints: `duty_min <= duty <= duty_max` and
//! `|duty_k - duty_{k-1}| <= rate_limit * T` for every step of the horizon, the first
//! against the duty applied last. Only the linear cost term and the first rate bound
//! change from step to step, so the solver is built once and updated in place.

use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use crate::control::lqr::DesignError;

use crate::analysis::linear::discretize;
use crate::analysis::linear::ControlStates;
use crate::analysis::linear::LinearModel;
use crate::analysis::riccati::solve_dare;
use crate::control::lqr::LqrWeights;
use crate::control::ControlError;
use crate::control::Controller;
use crate::models::sagittal::SagittalState;

/// Settings of the MPC.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MpcSettings {
    /// Controller period, s. Default 0.02 (50 Hz).
    pub period_s: f64,
    /// Horizon, steps. Default 50 (1 s at 50 Hz, about one phugoid period).
    pub horizon: usize,
    /// Lower duty limit, percent. Default 50: the bundled tables start at 50 %, and
    /// below that the model only holds its 50 % values, so commanding less buys nothing
    /// the model can predict.
    pub duty_min_pct: f64,
    /// Upper duty limit, percent. Default 100.
    pub duty_max_pct: f64,
    /// Largest change of the duty per second, %/s. Default 250 (5 % per 50 Hz step).
    pub rate_limit_pct_per_s: f64,
    /// Stage weights (the same as the LQR's by default).
    pub weights: LqrWeights,
    /// Weight of the duty change between steps, 1/%^2. Default 0.
    pub rate_weight_per_pct2: f64,
}

impl MpcSettings {
    /// Defaults for `states`.
    pub fn new(states: ControlStates) -> Self {
        Self {
            period_s: 0.02,
            horizon: 50,
            duty_min_pct: 50.0,
            duty_max_pct: 100.0,
            rate_limit_pct_per_s: 250.0,
            weights: LqrWeights::bryson(states),
            rate_weight_per_pct2: 0.0,
        }
    }

    fn validate(&self, trim_duty_pct: f64) -> Result<(), DesignError> {
        let bad = |m: String| Err(DesignError::InvalidSetting(m));
        if !(self.period_s.is_finite() && self.period_s > 0.0) {
            return bad(format!("period_s must be positive, got {}", self.period_s));
        }
        if self.horizon == 0 || self.horizon > 1000 {
            return bad(format!(
                "horizon must be 1 to 1000 steps, got {}",
                self.horizon
            ));
        }
        if !(0.0 <= self.duty_min_pct
            && self.duty_min_pct < self.duty_max_pct
            && self.duty_max_pct <= 100.0)
        {
            return bad(format!(
                "duty limits must satisfy 0 <= min < max <= 100, got {} and {}",
                self.duty_min_pct, self.duty_max_pct
            ));
        }
        if !(self.duty_min_pct..=self.duty_max_pct).contains(&trim_duty_pct) {
            return bad(format!(
                "the trim duty {trim_duty_pct} % lies outside the limits {} to {} %",
                self.duty_min_pct, self.duty_max_pct
            ));
        }
        if !(self.rate_limit_pct_per_s.is_finite() && self.rate_limit_pct_per_s > 0.0) {
            return bad("rate_limit_pct_per_s must be positive".into());
        }
        if !(self.rate_weight_per_pct2.is_finite() && self.rate_weight_per_pct2 >= 0.0) {
            return bad("rate_weight_per_pct2 must be non-negative".into());
        }
        Ok(())
    }
}

/// Statistics of the solves so far.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct SolveStats {
    /// Programmes solved.
    pub solves: u64,
    /// Mean wall time per solve, s.
    pub mean_s: f64,
    /// Longest solve, s.
    pub max_s: f64,
    /// Mean interior-point iterations per solve.
    pub mean_iterations: f64,
    /// Solves that ended with reduced accuracy (Clarabel's `AlmostSolved`).
    pub almost_solved: u64,
}

/// The MPC as a controller.
pub struct MpcController {
    settings: MpcSettings,
    model: LinearModel,
    states: ControlStates,
    target_z_m: f64,
    /// `Gamma' Qbar Phi` (N x n): the linear cost is `F x0`.
    f_x: DMatrix<f64>,
    solver: DefaultSolver<f64>,
    b: Vec<f64>,
    q: Vec<f64>,
    last: Option<(f64, f64)>,
    previous: f64,
    times_s: Vec<f64>,
    iterations: u64,
    almost: u64,
}

impl std::fmt::Debug for MpcController {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MpcController")
            .field("settings", &self.settings)
            .field("states", &self.states)
            .field("target_z_m", &self.target_z_m)
            .finish_non_exhaustive()
    }
}

impl MpcController {
    /// Builds the MPC on `model` over `states`, regulating the altitude to `target_z_m`
    /// when the states include z.
    pub fn new(
        model: &LinearModel,
        states: ControlStates,
        target_z_m: f64,
        settings: MpcSettings,
    ) -> Result<Self, DesignError> {
        let d0 = model.trim.duty_pct;
        settings.validate(d0)?;
        model
            .check_states(states)
            .map_err(DesignError::InvalidSetting)?;
        let n_x = states.len();
        let n = settings.horizon;
        let (ac, bc) = model.reduced(states);
        let (ad, bd) = discretize(&ac, &bc, settings.period_s);
        let w = &settings.weights;
        if w.q_diag.len() != n_x {
            return Err(DesignError::InvalidSetting(format!(
                "{} state weights given for {n_x} states",
                w.q_diag.len()
            )));
        }
        let q = DMatrix::from_diagonal(&DVector::from_vec(w.q_diag.clone()));
        let r = DMatrix::from_element(1, 1, w.r_per_pct2);
        let terminal = solve_dare(&ad, &bd, &q, &r)?.x;
        // Phi stacks A^1 .. A^N; Gamma[k][j] = A^(k-j) B for j <= k.
        let mut powers = vec![DMatrix::<f64>::identity(n_x, n_x)];
        for k in 1..=n {
            let next = &ad * &powers[k - 1];
            powers.push(next);
        }
        let mut phi = DMatrix::zeros(n * n_x, n_x);
        let mut gamma = DMatrix::zeros(n * n_x, n);
        for k in 0..n {
            phi.view_mut((k * n_x, 0), (n_x, n_x))
                .copy_from(&powers[k + 1]);
            for j in 0..=k {
                gamma
                    .view_mut((k * n_x, j), (n_x, 1))
                    .copy_from(&(&powers[k - j] * &bd));
            }
        }
        let mut qbar = DMatrix::zeros(n * n_x, n * n_x);
        for k in 0..n {
            let blk = if k + 1 == n { &terminal } else { &q };
            qbar.view_mut((k * n_x, k * n_x), (n_x, n_x)).copy_from(blk);
        }
        let gtq = gamma.transpose() * &qbar;
        let mut h = &gtq * &gamma + DMatrix::identity(n, n) * w.r_per_pct2;
        let rho = settings.rate_weight_per_pct2;
        for k in 0..n {
            // rho (du_k - du_{k-1})^2, the first against the previous applied value.
            h[(k, k)] += if k + 1 < n { 2.0 * rho } else { rho };
            if k + 1 < n {
                h[(k, k + 1)] -= rho;
                h[(k + 1, k)] -= rho;
            }
        }
        let f_x = &gtq * &phi;
        // Upper triangle of P = 2H for 0.5 U'PU + q'U.
        let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
        for c in 0..n {
            for rr in 0..=c {
                rowval.push(rr);
                nzval.push(2.0 * h[(rr, c)]);
            }
            colptr.push(rowval.len());
        }
        let p = CscMatrix::new(n, n, colptr, rowval, nzval);
        // Rows: [I; -I; D; -D] with D the first-difference matrix.
        let m = 4 * n;
        let mut trip = (Vec::new(), Vec::new(), Vec::new());
        let mut push = |r: usize, c: usize, v: f64| {
            trip.0.push(r);
            trip.1.push(c);
            trip.2.push(v);
        };
        for k in 0..n {
            push(k, k, 1.0);
            push(n + k, k, -1.0);
            push(2 * n + k, k, 1.0);
            push(3 * n + k, k, -1.0);
            if k > 0 {
                push(2 * n + k, k - 1, -1.0);
                push(3 * n + k, k - 1, 1.0);
            }
        }
        let a = CscMatrix::new_from_triplets(m, n, trip.0, trip.1, trip.2);
        let step = settings.rate_limit_pct_per_s * settings.period_s;
        let mut b = vec![0.0; m];
        for k in 0..n {
            b[k] = settings.duty_max_pct - d0;
            b[n + k] = d0 - settings.duty_min_pct;
            b[2 * n + k] = step;
            b[3 * n + k] = step;
        }
        let qv = vec![0.0; n];
        let solver_settings = DefaultSettings {
            verbose: false,
            presolve_enable: false,
            input_sparse_dropzeros: false,
            max_iter: 100,
            ..DefaultSettings::default()
        };
        let solver =
            DefaultSolver::new(&p, &qv, &a, &b, &[NonnegativeConeT(m)], solver_settings)
                .map_err(|e| DesignError::InvalidSetting(format!("QP set-up failed: {e:?}")))?;
        Ok(Self {
            settings,
            model: model.clone(),
            states,
            target_z_m,
            f_x,
            solver,
            b,
            q: qv,
            last: None,
            previous: d0,
            times_s: Vec::new(),
            iterations: 0,
            almost: 0,
        })
    }

    /// Declares the duty flown before the first step (the first rate limit is counted
    /// from it); default the trim duty. Clamped to the duty limits.
    pub fn set_previous_duty(&mut self, duty_pct: f64) {
        self.previous = duty_pct.clamp(self.settings.duty_min_pct, self.settings.duty_max_pct);
    }

    /// The settings.
    pub fn settings(&self) -> &MpcSettings {
        &self.settings
    }

    /// Wall time of every solve so far, s, in order.
    pub fn solve_times_s(&self) -> &[f64] {
        &self.times_s
    }

    /// Summary of the solves so far.
    pub fn stats(&self) -> SolveStats {
        let n = self.times_s.len();
        SolveStats {
            solves: n as u64,
            mean_s: if n > 0 {
                self.times_s.iter().sum::<f64>() / n as f64
            } else {
                0.0
            },
            max_s: self.times_s.iter().copied().fold(0.0, f64::max),
            mean_iterations: if n > 0 {
                self.iterations as f64 / n as f64
            } else {
                0.0
            },
            almost_solved: self.almost,
        }
    }

    /// Solves the programme at state `s` with `prev_duty_pct` applied last; returns the
    /// planned duty sequence, percent.
    pub fn plan(
        &mut self,
        t_s: f64,
        s: &SagittalState,
        prev_duty_pct: f64,
    ) -> Result<Vec<f64>, ControlError> {
        let n = self.settings.horizon;
        let d0 = self.model.trim.duty_pct;
        let x0 = DVector::from_vec(self.model.deviation(self.states, s, self.target_z_m));
        if x0.iter().any(|v| !v.is_finite()) {
            return Err(ControlError::Failed {
                t_s,
                reason: "MPC state is not finite".into(),
            });
        }
        let prev = prev_duty_pct - d0;
        let fx = &self.f_x * &x0;
        let rho = self.settings.rate_weight_per_pct2;
        for k in 0..n {
            self.q[k] = 2.0 * fx[k];
        }
        self.q[0] -= 2.0 * rho * prev;
        let step = self.settings.rate_limit_pct_per_s * self.settings.period_s;
        self.b[2 * n] = step + prev;
        self.b[3 * n] = step - prev;
        let fail = |reason: String| ControlError::Failed { t_s, reason };
        self.solver
            .update_q(&self.q)
            .map_err(|e| fail(format!("QP update: {e:?}")))?;
        self.solver
            .update_b(&self.b)
            .map_err(|e| fail(format!("QP update: {e:?}")))?;
        let start = Instant::now();
        self.solver.solve();
        self.times_s.push(start.elapsed().as_secs_f64());
        self.iterations += u64::from(self.solver.info.iterations);
        match self.solver.solution.status {
            SolverStatus::Solved => {}
            SolverStatus::AlmostSolved => self.almost += 1,
            other => return Err(fail(format!("QP not solved: {other:?}"))),
        }
        Ok(self.solver.solution.x.iter().map(|u| u + d0).collect())
    }
}

impl Controller for MpcController {
    fn duty_pct(&mut self, t_s: f64, s: &SagittalState) -> Result<f64, ControlError> {
        if let Some((t0, held)) = self.last {
            if t_s < t0 + self.settings.period_s - 1e-9 {
                return Ok(held);
            }
        }
        // Before the first step: the declared previous duty (default the trim's).
        let prev = self.last.map_or(self.previous, |l| l.1);
        let plan = self.plan(t_s, s, prev)?;
        let step = self.settings.rate_limit_pct_per_s * self.settings.period_s;
        // The interior-point solution meets the bounds to its tolerance (~1e-8); clip so
        // the limits hold exactly.
        let out = plan[0]
            .clamp(prev - step, prev + step)
            .clamp(self.settings.duty_min_pct, self.settings.duty_max_pct);
        self.last = Some((t_s, out));
        Ok(out)
    }
}
