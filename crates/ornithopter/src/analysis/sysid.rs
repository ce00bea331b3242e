//! System identification of the heading model (report Section 4.1, Figure 4.1).
//!
//! Fits `theta(s) = K e^{-tau s} / (1 + R s) u(s)` to a logged step response by
//! nonlinear least squares (Levenberg-Marquardt on 2 or 3 parameters, written here
//! on top of nalgebra; the problem is too small to justify a solver crate).
//!
//! The model acts on deviations: the output before the step is taken as the mean
//! measured heading before the step, and the input as the reference minus its first
//! value. The logged reference is treated as a zero-order hold (each sample held
//! until the next), which is how a commanded heading behaves; with a delay `tau` the
//! held input switches at `t_j + tau`, and the response is propagated exactly across
//! each switch, so the residual is a smooth function of `tau` and the fit can
//! identify delays shorter than a sample interval.

use nalgebra::{DMatrix, DVector};

pub use crate::formats::step_log::StepLog;

/// Why a log cannot be fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SysIdError {
    /// Fewer samples than the fit needs.
    #[error("log too short: {found} {what}, need at least {needed}")]
    TooShort {
        /// What was counted.
        what: &'static str,
        /// How many were found.
        found: usize,
        /// How many are needed.
        needed: usize,
    },
    /// Columns of different lengths.
    #[error(
        "columns have different lengths (time {time}, reference {reference}, measured {measured})"
    )]
    LengthMismatch {
        /// Time samples.
        time: usize,
        /// Reference samples.
        reference: usize,
        /// Measured samples.
        measured: usize,
    },
    /// Time does not increase strictly, or a value is not finite.
    #[error("bad sample {index}: {reason}")]
    BadSample {
        /// Zero-based sample index.
        index: usize,
        /// What is wrong.
        reason: String,
    },
    /// The reference does not change.
    #[error("no step in the reference heading (it changes by {change_rad:.3e} rad; need at least {min_rad:.1e} rad)")]
    NoStep {
        /// Change from first to last reference, rad.
        change_rad: f64,
        /// Smallest accepted step, rad.
        min_rad: f64,
    },
    /// The measured heading is constant or does not follow the step.
    #[error("measured heading does not respond to the step ({0})")]
    NoResponse(String),
    /// The log ends before the response settles, so K and R cannot be told apart.
    #[error("log ends {after_step_s:.3} s after the step but the fitted time constant is {r_s:.3} s: record at least {needed_s:.3} s after the step")]
    NotSettled {
        /// Duration recorded after the step, s.
        after_step_s: f64,
        /// Fitted time constant, s.
        r_s: f64,
        /// Duration needed, s.
        needed_s: f64,
    },
    /// The optimiser did not converge.
    #[error("fit did not converge: {0}")]
    NoConvergence(String),
    /// An option is out of range.
    #[error("invalid option: {0}")]
    InvalidOption(String),
    /// The fit produced a value that is not finite (the log cannot pin it down).
    #[error("the fit is not finite ({0}); the log does not determine the model")]
    NonFinite(String),
}

/// Options of [`fit_step_response`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SysIdOptions {
    /// Also fit a pure input delay. Default false (the report fits K and R only).
    pub fit_delay: bool,
    /// Forward speed used to turn the rise time into a minimum turning radius, m/s.
    /// Default 1.2 (report Section 4.1).
    pub speed_mps: f64,
}

impl Default for SysIdOptions {
    fn default() -> Self {
        Self {
            fit_delay: false,
            speed_mps: crate::models::yaw::DEFAULT_SPEED_MPS,
        }
    }
}

/// Result of a fit.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SysIdFit {
    /// Gain `K`, dimensionless.
    pub k: f64,
    /// One-sigma standard error of `K`.
    pub k_std: f64,
    /// Time constant `R`, s.
    pub r_s: f64,
    /// One-sigma standard error of `R`, s.
    pub r_s_std: f64,
    /// Pure delay, s (0 when not fitted).
    pub delay_s: f64,
    /// One-sigma standard error of the delay, s (0 when not fitted).
    pub delay_s_std: f64,
    /// Whether the delay was a fitted parameter.
    pub delay_fitted: bool,
    /// Root-mean-square residual, rad.
    pub rms_residual_rad: f64,
    /// Sum of squared residuals, rad^2.
    pub sse_rad2: f64,
    /// Number of samples fitted.
    pub samples: usize,
    /// Time of the step (first sample at the new reference), s.
    pub step_time_s: f64,
    /// Step amplitude of the reference, rad (signed).
    pub step_amplitude_rad: f64,
    /// Measured heading before the step (mean), rad.
    pub initial_heading_rad: f64,
    /// 10-90 % rise time of the fitted model, `R ln 9`, s.
    pub rise_time_s: f64,
    /// 10-90 % rise time read off the measured samples (first crossings, linearly
    /// interpolated), s; `None` if the measurement never reaches 90 %.
    pub measured_rise_time_s: Option<f64>,
    /// Speed the radius is computed for, m/s.
    pub speed_mps: f64,
    /// Minimum turning radius `v t_rise / |step|`: the report's rule (a 90-degree turn
    /// takes the rise time at speed v), m.
    pub min_turn_radius_m: f64,
    /// Levenberg-Marquardt iterations used.
    pub iterations: usize,
}

/// Smallest reference change accepted as a step, rad.
pub const MIN_STEP_RAD: f64 = 1e-3;
/// Fewest samples after the step.
pub const MIN_SAMPLES_AFTER_STEP: usize = 10;

/// Model response at the log's sample times for parameters `K`, `R`, delay.
pub fn model_response(
    log: &StepLog,
    initial_heading_rad: f64,
    k: f64,
    r_s: f64,
    delay_s: f64,
) -> Vec<f64> {
    let t = &log.time_s;
    let n = t.len();
    let mut out = Vec::with_capacity(n);
    if n == 0 {
        return out;
    }
    let u0 = log.reference_rad[0];
    let r = r_s.max(1e-9);
    let mut y = 0.0;
    let mut u = 0.0;
    let mut tc = t[0];
    let mut next = 0usize;
    out.push(initial_heading_rad);
    for i in 1..n {
        while next < n && t[next] + delay_s <= t[i] {
            let ts = (t[next] + delay_s).max(tc);
            y = k * u + (y - k * u) * (-(ts - tc) / r).exp();
            tc = ts;
            u = log.reference_rad[next] - u0;
            next += 1;
        }
        y = k * u + (y - k * u) * (-(t[i] - tc) / r).exp();
        tc = t[i];
        out.push(initial_heading_rad + y);
    }
    out
}

fn check_log(log: &StepLog) -> Result<(usize, f64), SysIdError> {
    let n = log.time_s.len();
    if log.reference_rad.len() != n || log.measured_rad.len() != n {
        return Err(SysIdError::LengthMismatch {
            time: n,
            reference: log.reference_rad.len(),
            measured: log.measured_rad.len(),
        });
    }
    if n < MIN_SAMPLES_AFTER_STEP + 1 {
        return Err(SysIdError::TooShort {
            what: "samples",
            found: n,
            needed: MIN_SAMPLES_AFTER_STEP + 1,
        });
    }
    for i in 0..n {
        let vals = [log.time_s[i], log.reference_rad[i], log.measured_rad[i]];
        if vals.iter().any(|v| !v.is_finite()) {
            return Err(SysIdError::BadSample {
                index: i,
                reason: "value is not a finite number".into(),
            });
        }
        if i > 0 && log.time_s[i] <= log.time_s[i - 1] {
            return Err(SysIdError::BadSample {
                index: i,
                reason: format!(
                    "time {} s does not increase (previous {} s)",
                    log.time_s[i],
                    log.time_s[i - 1]
                ),
            });
        }
    }
    let amp = log.reference_rad[n - 1] - log.reference_rad[0];
    if amp.abs() < MIN_STEP_RAD {
        return Err(SysIdError::NoStep {
            change_rad: amp,
            min_rad: MIN_STEP_RAD,
        });
    }
    let step_idx = (0..n)
        .find(|&i| (log.reference_rad[i] - log.reference_rad[0]).abs() >= 0.5 * amp.abs())
        .unwrap_or(0);
    let after = n - step_idx;
    if after < MIN_SAMPLES_AFTER_STEP {
        return Err(SysIdError::TooShort {
            what: "samples after the step",
            found: after,
            needed: MIN_SAMPLES_AFTER_STEP,
        });
    }
    Ok((step_idx, amp))
}

fn sse(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum()
}

/// Fits `K`, `R` (and optionally a delay) to a step-response log.
pub fn fit_step_response(log: &StepLog, opts: &SysIdOptions) -> Result<SysIdFit, SysIdError> {
    if !(opts.speed_mps.is_finite() && opts.speed_mps > 0.0) {
        return Err(SysIdError::InvalidOption(format!(
            "speed must be a positive number of m/s, got {}",
            opts.speed_mps
        )));
    }
    let (step_idx, amp) = check_log(log)?;
    let n = log.time_s.len();
    let t_step = log.time_s[step_idx];
    let y = &log.measured_rad;
    let y_pre = if step_idx > 0 {
        y[..step_idx].iter().sum::<f64>() / step_idx as f64
    } else {
        y[0]
    };
    let mean = y.iter().sum::<f64>() / n as f64;
    let spread = y.iter().map(|v| (v - mean).abs()).fold(0.0, f64::max);
    if spread < 1e-12 {
        return Err(SysIdError::NoResponse(
            "the measured heading is constant".into(),
        ));
    }
    // Initial guess: K from the settled tail, R from the 63 % crossing.
    let tail = (n - step_idx).div_ceil(10).max(1);
    let y_end = y[n - tail..].iter().sum::<f64>() / tail as f64;
    let k0 = (y_end - y_pre) / amp;
    if k0.is_nan() || k0 <= 0.05 {
        return Err(SysIdError::NoResponse(format!(
            "the measured heading settles at {:.3} of the step (needs to follow it)",
            k0
        )));
    }
    let target = y_pre + 0.632 * (y_end - y_pre);
    let r0 = (step_idx..n)
        .find(|&i| (y[i] - target) * amp.signum() >= 0.0)
        .map(|i| (log.time_s[i] - t_step).max(0.02))
        .unwrap_or(0.5);
    let np = if opts.fit_delay { 3 } else { 2 };
    let mut p = vec![k0, r0, if opts.fit_delay { 0.01 } else { 0.0 }];

    let residuals = |p: &[f64]| -> Vec<f64> {
        let m = model_response(log, y_pre, p[0], p[1], p[2]);
        m.iter().zip(y).map(|(a, b)| a - b).collect()
    };
    let project = |p: &mut [f64]| {
        p[1] = p[1].max(1e-4);
        p[2] = p[2].max(0.0);
    };
    let jacobian = |p: &[f64], r0v: &[f64]| -> DMatrix<f64> {
        let mut j = DMatrix::zeros(n, np);
        for c in 0..np {
            let h = 1e-6 * p[c].abs().max(1e-2);
            let mut pp = p.to_vec();
            let mut pm = p.to_vec();
            pp[c] += h;
            pm[c] -= h;
            // The delay sits on a bound at zero: difference forwards there.
            let (rp, rm, scale) = if c == 2 && pm[c] < 0.0 {
                (residuals(&pp), r0v.to_vec(), h)
            } else {
                (residuals(&pp), residuals(&pm), 2.0 * h)
            };
            for i in 0..n {
                j[(i, c)] = (rp[i] - rm[i]) / scale;
            }
        }
        j
    };

    let mut r = residuals(&p);
    let mut s = sse(&r);
    let mut lambda = 1e-3;
    let mut iterations = 0;
    let mut converged = false;
    for it in 0..200 {
        iterations = it + 1;
        let j = jacobian(&p, &r);
        let jt = j.transpose();
        let a = &jt * &j;
        let g = &jt * DVector::from_column_slice(&r);
        let mut accepted = false;
        while lambda < 1e12 {
            let mut m = a.clone();
            for d in 0..np {
                m[(d, d)] += lambda * a[(d, d)].max(1e-12);
            }
            let Some(delta) = m.lu().solve(&(-&g)) else {
                lambda *= 10.0;
                continue;
            };
            let mut trial = p.clone();
            for d in 0..np {
                trial[d] += delta[d];
            }
            project(&mut trial);
            let rt = residuals(&trial);
            let st = sse(&rt);
            if st.is_finite() && st <= s {
                let step_small =
                    (0..np).all(|d| (trial[d] - p[d]).abs() <= 1e-10 * p[d].abs().max(1e-3));
                let rel = (s - st) / s.max(1e-300);
                p = trial;
                r = rt;
                s = st;
                lambda = (lambda / 10.0).max(1e-12);
                accepted = true;
                if rel < 1e-14 || step_small {
                    converged = true;
                }
                break;
            }
            lambda *= 10.0;
        }
        if !accepted {
            // No downhill step at any damping: at a minimum to working precision.
            converged = true;
        }
        if converged {
            break;
        }
    }
    if !converged {
        return Err(SysIdError::NoConvergence(format!(
            "no convergence after {iterations} iterations"
        )));
    }
    let j = jacobian(&p, &r);
    let a = j.transpose() * &j;
    let dof = (n - np).max(1) as f64;
    let s2 = s / dof;
    let cov = a.try_inverse().ok_or_else(|| {
        SysIdError::NoConvergence("parameters not identifiable (singular Jacobian)".into())
    })?;
    let std = |d: usize| (s2 * cov[(d, d)]).max(0.0).sqrt();
    let after_step_s = log.time_s[n - 1] - t_step;
    let needed_s = 2.0 * p[1] + p[2];
    if after_step_s < needed_s {
        return Err(SysIdError::NotSettled {
            after_step_s,
            r_s: p[1],
            needed_s,
        });
    }
    let rise = p[1] * 9f64.ln();
    let final_dev = p[0] * amp;
    let cross = |frac: f64| -> Option<f64> {
        let lvl = frac * final_dev;
        (step_idx.max(1)..n).find_map(|i| {
            let a = (y[i - 1] - y_pre) * amp.signum();
            let b = (y[i] - y_pre) * amp.signum();
            let l = lvl * amp.signum();
            (a < l && b >= l).then(|| {
                log.time_s[i - 1] + (l - a) / (b - a) * (log.time_s[i] - log.time_s[i - 1])
            })
        })
    };
    let measured_rise = match (cross(0.1), cross(0.9)) {
        (Some(a), Some(b)) if b > a => Some(b - a),
        _ => None,
    };
    let fit = SysIdFit {
        k: p[0],
        k_std: std(0),
        r_s: p[1],
        r_s_std: std(1),
        delay_s: p[2],
        delay_s_std: if opts.fit_delay { std(2) } else { 0.0 },
        delay_fitted: opts.fit_delay,
        rms_residual_rad: (s / n as f64).sqrt(),
        sse_rad2: s,
        samples: n,
        step_time_s: t_step,
        step_amplitude_rad: amp,
        initial_heading_rad: y_pre,
        rise_time_s: rise,
        measured_rise_time_s: measured_rise,
        speed_mps: opts.speed_mps,
        min_turn_radius_m: opts.speed_mps * rise / amp.abs(),
        iterations,
    };
    let bad: Vec<String> = [
        ("K", fit.k),
        ("K's standard error", fit.k_std),
        ("R", fit.r_s),
        ("R's standard error", fit.r_s_std),
        ("delay", fit.delay_s),
        ("delay's standard error", fit.delay_s_std),
        ("rms residual", fit.rms_residual_rad),
        ("rise time", fit.rise_time_s),
        ("minimum turning radius", fit.min_turn_radius_m),
    ]
    .iter()
    .filter(|(_, v)| !v.is_finite())
    .map(|(n, v)| format!("{n} = {v}"))
    .collect();
    if !bad.is_empty() {
        return Err(SysIdError::NonFinite(bad.join(", ")));
    }
    Ok(fit)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn synthetic(k: f64, r: f64, delay: f64, noise: f64, seed: u64) -> StepLog {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let mut log = StepLog::default();
        let amp = std::f64::consts::FRAC_PI_2;
        for i in 0..=500 {
            let t = -1.0 + i as f64 * 0.01;
            let te = t - delay;
            let y = if te >= 0.0 {
                k * amp * (1.0 - (-te / r).exp())
            } else {
                0.0
            };
            // Uniform noise of the given standard deviation.
            let e = noise * 3f64.sqrt() * (2.0 * rng.random::<f64>() - 1.0);
            log.time_s.push(t);
            log.reference_rad.push(if t >= -1e-9 { amp } else { 0.0 });
            log.measured_rad.push(y + e);
        }
        log
    }

    #[test]
    fn val_recovers_planted_k_and_r_from_noisy_log() {
        let log = synthetic(0.8, 0.45, 0.0, 0.02, 7);
        let fit = fit_step_response(&log, &SysIdOptions::default()).unwrap();
        assert!((fit.k - 0.8).abs() < 4.0 * fit.k_std.max(1e-3), "{fit:?}");
        assert!(
            (fit.r_s - 0.45).abs() < 4.0 * fit.r_s_std.max(1e-3),
            "{fit:?}"
        );
        assert!((fit.k - 0.8).abs() < 0.01 && (fit.r_s - 0.45).abs() < 0.01);
        assert!((fit.rms_residual_rad - 0.02).abs() < 0.004);
    }

    #[test]
    fn val_recovers_planted_delay_between_samples() {
        let log = synthetic(0.95, 0.62, 0.083, 0.01, 11);
        let fit = fit_step_response(
            &log,
            &SysIdOptions {
                fit_delay: true,
                ..Default::default()
            },
        )
        .unwrap();
        assert!((fit.delay_s - 0.083).abs() < 0.01, "{fit:?}");
        assert!((fit.k - 0.95).abs() < 0.01, "{fit:?}");
        assert!((fit.r_s - 0.62).abs() < 0.02, "{fit:?}");
        // Ignoring the delay must fit worse.
        let nodelay = fit_step_response(&log, &SysIdOptions::default()).unwrap();
        assert!(nodelay.sse_rad2 > 1.5 * fit.sse_rad2);
    }

    #[test]
    fn val_noise_free_fit_is_exact_and_radius_follows_report_rule() {
        let log = synthetic(0.95, 0.62, 0.0, 0.0, 1);
        let fit = fit_step_response(&log, &SysIdOptions::default()).unwrap();
        assert!(
            (fit.k - 0.95).abs() < 1e-6 && (fit.r_s - 0.62).abs() < 1e-6,
            "{fit:?}"
        );
        let expect_radius = 1.2 * 0.62 * 9f64.ln() / std::f64::consts::FRAC_PI_2;
        assert!((fit.min_turn_radius_m - expect_radius).abs() < 1e-5);
        let mr = fit.measured_rise_time_s.unwrap();
        assert!((mr - fit.rise_time_s).abs() < 0.02, "{mr}");
    }

    #[test]
    fn regress_constant_log_is_rejected() {
        let mut log = synthetic(0.95, 0.62, 0.0, 0.0, 1);
        log.measured_rad.iter_mut().for_each(|v| *v = 0.3);
        assert!(matches!(
            fit_step_response(&log, &SysIdOptions::default()),
            Err(SysIdError::NoResponse(_))
        ));
    }

    #[test]
    fn regress_log_without_step_is_rejected() {
        let mut log = synthetic(0.95, 0.62, 0.0, 0.01, 1);
        log.reference_rad.iter_mut().for_each(|v| *v = 0.0);
        assert!(matches!(
            fit_step_response(&log, &SysIdOptions::default()),
            Err(SysIdError::NoStep { .. })
        ));
    }

    #[test]
    fn regress_too_short_logs_are_rejected() {
        let mut log = synthetic(0.95, 0.62, 0.0, 0.01, 1);
        log.time_s.truncate(5);
        log.reference_rad.truncate(5);
        log.measured_rad.truncate(5);
        assert!(matches!(
            fit_step_response(&log, &SysIdOptions::default()),
            Err(SysIdError::TooShort { .. })
        ));
        // Stops 0.3 s after the step: the response has not settled.
        let mut log = synthetic(0.95, 0.62, 0.0, 0.01, 1);
        log.time_s.truncate(131);
        log.reference_rad.truncate(131);
        log.measured_rad.truncate(131);
        assert!(fit_step_response(&log, &SysIdOptions::default()).is_err());
    }
}
