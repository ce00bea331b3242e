//! System identification of the heading model (report Section 4.1, Figure 4.1).
//!
//! The model is a first-order lag from an input `u` (held between its samples, delayed
//! by `tau`) to an output `x`: `x' = (K u(t - tau) - x) / R`, on deviations from the
//! state before the first step. Which signals are `u` and `x` depends on the log:
//!
//! - a **reference heading** drives the report's heading model (eq. 1.2): `x` is the
//!   heading, K is dimensionless, R in s;
//! - a **reference heading rate** or a **tail command** drives the heading *rate*
//!   (a constant tail command turns the vehicle at a constant rate, so it cannot set
//!   the heading): `x` is the heading rate, K is dimensionless for a rate reference and
//!   rad/s per percent for a tail command. The rate model is fitted on a measured heading
//!   rate when the log has one, otherwise on the heading, its integral (with the
//!   heading's offset and the pre-step rate fitted too).
//!
//! Before the fit, headings are unwrapped, the segment is cut (`t0_s`, `t1_s`) and the
//! input's steps are found; an input that is not a step (constant, a ramp, noise, a
//! drift, steps held shorter than R) is refused. Several steps are fitted jointly. The
//! fit itself is in `fit` (variable projection, bounded 1-D searches, the delay by its
//! profile); its quality (R^2, the RMS residual as a fraction of the step's settled
//! response, per step) is reported and a poor fit is warned about. See docs/yaw.md.

mod error;
mod fit;
pub mod model;
mod prepare;
pub mod text;

pub use crate::formats::step_log::{HeadingLog, InputKind, Signal, StepLog};
pub use error::{SegmentBound, SysIdError};
pub use fit::CHI2_1_95;
pub use prepare::{
    unwrap, Output, MIN_SAMPLES_AFTER_STEP, MIN_SAMPLES_BEFORE_STEP, PLATEAU_TOLERANCE,
    STEP_FRACTION,
};

use crate::limits::MAX_SYSID_SPEED_MPS;
use prepare::shown;

/// An RMS residual above this fraction of the step's settled response (`|K step|`, or
/// `|K step R|` for the rate model fitted on the heading) is warned about as a poor fit:
/// 5 % is 4.5 degrees on a 90-degree step, four times the 1-degree noise of an attitude
/// estimate, so a residual above it is model mismatch rather than sensor noise.
pub const POOR_FIT_FRACTION: f64 = 0.05;

/// A gain below this is no following: a reference input's K must exceed it.
pub const MIN_REFERENCE_GAIN: f64 = 0.05;

/// Options of an identification.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SysIdOptions {
    /// Also fit a pure input delay (default false: the report fits K and R only).
    pub fit_delay: bool,
    /// Forward speed for the minimum turning radius of the heading model, m/s. `None`:
    /// 1.2 (report Section 4.1) for a reference-heading log; only that model has the
    /// radius, so a speed given for another input is refused.
    pub speed_mps: Option<f64>,
    /// Segment start, s. Default: the first time with both the input and the measurement.
    pub t0_s: Option<f64>,
    /// Segment end, s. Default: the last measured sample.
    pub t1_s: Option<f64>,
}

/// An identification: a log and its options.
#[derive(Debug, Clone, PartialEq)]
pub struct SysIdRequest {
    /// The log.
    pub log: HeadingLog,
    /// The options.
    pub options: SysIdOptions,
}

/// One step of the input, as fitted.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StepReport {
    /// Time of the step, s.
    pub time_s: f64,
    /// Signed size, in the input's unit (`input_unit`).
    pub amplitude: f64,
    /// How long the input holds after it (to the next step or the segment's end), s.
    pub hold_s: f64,
    /// Measured samples in the hold.
    pub samples: usize,
    /// RMS residual over the hold as a fraction of this step's settled response.
    pub rms_residual_fraction: f64,
    /// Above [`POOR_FIT_FRACTION`].
    pub poor_fit: bool,
}

/// Result of an identification.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SysIdFit {
    /// What drove the heading.
    pub input: InputKind,
    /// Unit of the input and of the step amplitudes: rad, rad/s or %.
    pub input_unit: &'static str,
    /// What the model was compared with.
    pub output: Output,
    /// The fitted equation.
    pub model: &'static str,
    /// Gain `K`.
    pub k: f64,
    /// One-sigma standard error of `K`.
    pub k_std: f64,
    /// Unit of `K`: `1` for a reference heading or rate, `rad/s per %` for a tail command.
    pub k_unit: &'static str,
    /// Time constant `R`, s.
    pub r_s: f64,
    /// One-sigma standard error of `R`, s.
    pub r_s_std: f64,
    /// Pure delay, s (0 when not fitted).
    pub delay_s: f64,
    /// One-sigma standard error of the delay from the Jacobian, s (0 when not fitted).
    pub delay_s_std: f64,
    /// Whether the delay was fitted.
    pub delay_fitted: bool,
    /// 95 % profile-likelihood interval of the delay, s.
    pub delay_ci95_s: Option<[f64; 2]>,
    /// Upper bound of the delay search (half the shortest hold), s.
    pub delay_search_max_s: Option<f64>,
    /// Coefficient of determination over the fitted samples.
    pub r_squared: f64,
    /// RMS residual as a fraction of the largest step's settled response.
    pub rms_residual_fraction: f64,
    /// The threshold above which the fit is called poor ([`POOR_FIT_FRACTION`]).
    pub poor_fit_threshold: f64,
    /// The fit is poor (overall or for a step).
    pub poor_fit: bool,
    /// RMS residual, rad (heading output).
    pub rms_residual_rad: Option<f64>,
    /// RMS residual, rad/s (heading-rate output).
    pub rms_residual_radps: Option<f64>,
    /// Sum of squared residuals, in the output's unit squared.
    pub sse: f64,
    /// Measured samples fitted.
    pub samples: usize,
    /// Input samples in the segment (with the one held at its start).
    pub input_samples: usize,
    /// Segment start, s.
    pub segment_t0_s: f64,
    /// Segment end, s.
    pub segment_t1_s: f64,
    /// The steps, in time order.
    pub steps: Vec<StepReport>,
    /// Time of the first step, s.
    pub step_time_s: f64,
    /// Largest heading step (signed), rad; `None` for a rate or command input.
    pub step_amplitude_rad: Option<f64>,
    /// 10-90 % rise time of the fitted lag, `R ln 9`, s (of the heading, or of the
    /// heading rate for the rate model).
    pub rise_time_s: f64,
    /// 10-90 % rise time read off the measured samples of the first step (first
    /// crossings, interpolated), s; `None` if they never reach 90 % or for the rate model
    /// fitted on the heading.
    pub measured_rise_time_s: Option<f64>,
    /// Speed the radius is computed for, m/s (heading model only).
    pub speed_mps: Option<f64>,
    /// Minimum turning radius `v t_rise / |step|` (the report's rule: a 90-degree turn
    /// takes the rise time at speed v) for the largest step, m (heading model only).
    pub min_turn_radius_m: Option<f64>,
    /// Jumps of 360 degrees unwrapping removed from the input.
    pub unwrapped_input_wraps: u64,
    /// Jumps of 360 degrees unwrapping removed from the measured heading (a noisy heading
    /// near +-180 degrees may cross it back and forth).
    pub unwrapped_measured_wraps: u64,
    /// What was done to the log.
    pub notes: Vec<String>,
    /// What the user should look at: a poor fit, a parameter the log does not pin down.
    pub warnings: Vec<String>,
    /// Model evaluations the searches used.
    pub evaluations: usize,
}

/// The fitted curves at the measured times (the segment's samples).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FitSeries {
    /// Times, s.
    pub time_s: Vec<f64>,
    /// The input held at those times (undelayed, headings unwrapped), SI.
    pub input: Vec<f64>,
    /// Measured (headings unwrapped), rad or rad/s.
    pub measured: Vec<f64>,
    /// The fitted model, same unit.
    pub fitted: Vec<f64>,
}

/// An identification's result and its curves.
#[derive(Debug, Clone, PartialEq)]
pub struct SysIdOutcome {
    /// The numbers.
    pub fit: SysIdFit,
    /// The curves.
    pub series: FitSeries,
}

impl SysIdRequest {
    /// Checks the options and the log's signals before any work.
    pub fn check(&self) -> Result<(), SysIdError> {
        let o = &self.options;
        if let Some(v) = o.speed_mps {
            if !(v.is_finite() && v > 0.0 && v <= MAX_SYSID_SPEED_MPS) {
                return Err(SysIdError::Speed {
                    value: v,
                    reason: format!("expected a speed in (0, {MAX_SYSID_SPEED_MPS}] m/s"),
                });
            }
            if self.log.input_kind != InputKind::ReferenceHeading {
                return Err(SysIdError::Speed {
                    value: v,
                    reason: format!(
                        "the speed sets the minimum turning radius, which only the heading model has; this log's input is a {}: remove the speed",
                        self.log.input_kind.describe()
                    ),
                });
            }
        }
        for (b, v) in [(SegmentBound::Start, o.t0_s), (SegmentBound::End, o.t1_s)] {
            if let Some(v) = v.filter(|v| !v.is_finite()) {
                return Err(SysIdError::Segment {
                    bound: b,
                    value: v,
                    reason: "must be a finite number".into(),
                });
            }
        }
        prepare::check_signal(&self.log.input)?;
        for s in [&self.log.heading, &self.log.rate].into_iter().flatten() {
            prepare::check_signal(s)?;
        }
        Ok(())
    }

    /// Identifies the model.
    pub fn run(&self) -> Result<SysIdOutcome, SysIdError> {
        self.check()?;
        let o = &self.options;
        let p = prepare::prepare(&self.log, o.t0_s, o.t1_s)?;
        let f = fit::fit(&p, o.fit_delay)?;
        report(&p, &f, o)
    }
}

/// Fits the heading model to a one-time-base step log (reference and measured heading).
pub fn fit_step_response(log: &StepLog, opts: &SysIdOptions) -> Result<SysIdFit, SysIdError> {
    SysIdRequest {
        log: HeadingLog::from_step_log(log, "the step log"),
        options: *opts,
    }
    .run()
    .map(|o| o.fit)
}

fn rms(r: &[f64]) -> f64 {
    (r.iter().map(|v| v * v).sum::<f64>() / r.len().max(1) as f64).sqrt()
}

fn report(
    p: &prepare::Prepared,
    f: &fit::Fitted,
    o: &SysIdOptions,
) -> Result<SysIdOutcome, SysIdError> {
    let kind = p.input_kind;
    let n = p.y.len();
    let resid: Vec<f64> = f.fitted.iter().zip(&p.y).map(|(m, y)| m - y).collect();
    // The gain first: a log the vehicle does not follow has no time constant to speak of.
    if kind != InputKind::TailCommand && f.k <= MIN_REFERENCE_GAIN {
        return Err(SysIdError::NoResponse(format!(
            "{} follows {} with a gain K = {:.3} (needs more than {MIN_REFERENCE_GAIN}): check that both use the same sign convention (clockwise positive) and that the columns are the right ones",
            p.output_name, p.input_name, f.k
        )));
    }
    if f.k.abs() <= 3.0 * f.std[0] {
        return Err(SysIdError::NoResponse(format!(
            "the gain K = {:.3e} is within three standard errors ({:.1e}) of zero",
            f.k, f.std[0]
        )));
    }
    let last = p.steps.last().expect("at least one step");
    if let Some(s) = p.steps[..p.steps.len() - 1]
        .iter()
        .find(|s| s.hold_s < f.r_s)
    {
        return Err(SysIdError::NotAStep {
            input: p.input_name.clone(),
            reason: format!(
                "its step at {:.3} s is held {:.3} s, less than the fitted R = {:.3} s, so the responses to its {} steps overlap as a ramp's do (a staircase)",
                s.time_s,
                s.hold_s,
                f.r_s,
                p.steps.len()
            ),
            advice: error::STEP_ADVICE,
        });
    }
    let needed = 2.0 * f.r_s + f.delay_s;
    if last.hold_s < needed {
        return Err(SysIdError::NotSettled {
            step_time_s: last.time_s,
            after_step_s: last.hold_s,
            r_s: f.r_s,
            needed_s: needed,
        });
    }
    let settled = |amp: f64| (f.k * amp).abs() * if p.integrate { f.r_s } else { 1.0 };
    let largest =
        p.steps
            .iter()
            .map(|s| s.amplitude)
            .fold(0.0f64, |a, b| if b.abs() > a.abs() { b } else { a });
    let total_rms = rms(&resid);
    let fraction = total_rms / settled(largest);
    let mean_y = p.y.iter().sum::<f64>() / n as f64;
    let sst: f64 = p.y.iter().map(|y| (y - mean_y) * (y - mean_y)).sum();
    let steps: Vec<StepReport> = p
        .steps
        .iter()
        .map(|s| {
            let fr = rms(&resid[s.first..s.end]) / settled(s.amplitude);
            StepReport {
                time_s: s.time_s,
                amplitude: s.amplitude,
                hold_s: s.hold_s,
                samples: s.samples(),
                rms_residual_fraction: fr,
                poor_fit: fr > POOR_FIT_FRACTION,
            }
        })
        .collect();
    let mut warnings = Vec::new();
    let pct = |v: f64| 100.0 * v;
    if fraction > POOR_FIT_FRACTION {
        warnings.push(format!(
            "poor fit: the RMS residual is {:.1} % of the step's settled response, above the {:.0} % threshold (4.5 degrees on a 90-degree step, four times an attitude estimate's 1-degree noise): the model does not describe this log (a delay not fitted, a saturated tail, a log that is not a step response?)",
            pct(fraction),
            pct(POOR_FIT_FRACTION)
        ));
    }
    for (i, s) in steps.iter().enumerate() {
        if s.poor_fit && steps.len() > 1 {
            warnings.push(format!(
                "poor fit of step {} (at {:.3} s, {}): its RMS residual is {:.1} % of its settled response, above {:.0} %",
                i + 1,
                s.time_s,
                shown(kind, s.amplitude),
                pct(s.rms_residual_fraction),
                pct(POOR_FIT_FRACTION)
            ));
        }
    }
    for (what, v, sd) in [
        ("K", f.k, f.std[0]),
        ("R", f.r_s, f.std[1]),
        ("the delay", f.delay_s, f.std[2]),
    ] {
        if sd > v.abs() && v != 0.0 {
            warnings.push(format!(
                "{what} = {v:.4} is poorly determined (standard error {sd:.4}): the log does not pin it down"
            ));
        }
    }
    if f.r_at_floor || f.r_s < p.median_dt_s {
        warnings.push(format!(
            "R = {:.4} s is shorter than the sample interval ({:.4} s): the log does not resolve it; log faster",
            f.r_s, p.median_dt_s
        ));
    }
    if let (true, Some(max)) = (f.delay_ci_open, f.delay_max_s) {
        warnings.push(format!(
            "the delay's 95 % interval reaches the search bound, {max:.3} s: the log bounds the delay only from below"
        ));
    }
    let first = &p.steps[0];
    if !p.integrate {
        // The model starts from rest: a trend before the first step breaks that.
        let (t, y) = (&p.ty[..first.first], &p.y[..first.first]);
        let m = t.len() as f64;
        let (tm, ym) = (t.iter().sum::<f64>() / m, y.iter().sum::<f64>() / m);
        let stt: f64 = t.iter().map(|t| (t - tm) * (t - tm)).sum();
        let slope = t
            .iter()
            .zip(y)
            .map(|(t, y)| (t - tm) * (y - ym))
            .sum::<f64>()
            / stt;
        let s2 = t
            .iter()
            .zip(y)
            .map(|(t, y)| (y - ym - slope * (t - tm)).powi(2))
            .sum::<f64>()
            / (m - 2.0);
        let change = slope * (first.time_s - p.t0_s);
        if change.abs() > POOR_FIT_FRACTION * settled(largest)
            && slope.abs() > 3.0 * (s2 / stt).sqrt()
        {
            warnings.push(format!(
                "the measurement moves by {:.1} % of the step's settled response over the {} samples before the first step: the model starts from rest at the segment's start ({:.3} s), so start it where the vehicle holds still",
                pct(change.abs() / settled(largest)),
                first.first,
                p.t0_s
            ));
        }
    }
    let measured_rise = (!p.integrate)
        .then(|| {
            let fin = f.k * first.amplitude;
            let sgn = fin.signum();
            let cross = |frac: f64| {
                let l = frac * fin.abs();
                (first.first.max(1)..first.end).find_map(|i| {
                    let a = (p.y[i - 1] - p.baseline) * sgn;
                    let b = (p.y[i] - p.baseline) * sgn;
                    (a < l && b >= l)
                        .then(|| p.ty[i - 1] + (l - a) / (b - a) * (p.ty[i] - p.ty[i - 1]))
                })
            };
            match (cross(0.1), cross(0.9)) {
                (Some(a), Some(b)) if b > a => Some(b - a),
                _ => None,
            }
        })
        .flatten();
    let rise = f.r_s * 9f64.ln();
    let heading_model = kind == InputKind::ReferenceHeading;
    let speed = heading_model.then(|| o.speed_mps.unwrap_or(crate::models::yaw::DEFAULT_SPEED_MPS));
    let heading_out = p.output == Output::Heading;
    let fit = SysIdFit {
        input: kind,
        input_unit: kind.si_unit(),
        output: p.output,
        model: match (heading_model, p.integrate) {
            (true, _) => "heading' = (K u(t - delay) - heading) / R, u the reference heading",
            (false, false) => "rate' = (K u(t - delay) - rate) / R, rate the heading rate",
            (false, true) => {
                "rate' = (K u(t - delay) - rate) / R, heading' = rate, fitted on the heading"
            }
        },
        k: f.k,
        k_std: f.std[0],
        k_unit: if kind == InputKind::TailCommand {
            "rad/s per %"
        } else {
            "1"
        },
        r_s: f.r_s,
        r_s_std: f.std[1],
        delay_s: f.delay_s,
        delay_s_std: f.std[2],
        delay_fitted: o.fit_delay,
        delay_ci95_s: f.delay_ci95_s,
        delay_search_max_s: f.delay_max_s,
        r_squared: if sst > 0.0 { 1.0 - f.sse / sst } else { 0.0 },
        rms_residual_fraction: fraction,
        poor_fit_threshold: POOR_FIT_FRACTION,
        poor_fit: fraction > POOR_FIT_FRACTION || steps.iter().any(|s| s.poor_fit),
        rms_residual_rad: heading_out.then_some(total_rms),
        rms_residual_radps: (!heading_out).then_some(total_rms),
        sse: f.sse,
        samples: n,
        input_samples: p.input_samples,
        segment_t0_s: p.t0_s,
        segment_t1_s: p.t1_s,
        steps,
        step_time_s: first.time_s,
        step_amplitude_rad: heading_model.then_some(largest),
        rise_time_s: rise,
        measured_rise_time_s: measured_rise,
        speed_mps: speed,
        min_turn_radius_m: speed.map(|v| v * rise / largest.abs()),
        unwrapped_input_wraps: p.input_wraps,
        unwrapped_measured_wraps: p.measured_wraps,
        notes: p.notes.clone(),
        warnings,
        evaluations: f.evaluations,
    };
    let bad: Vec<String> = [
        ("K", fit.k),
        ("K's standard error", fit.k_std),
        ("R", fit.r_s),
        ("R's standard error", fit.r_s_std),
        ("delay", fit.delay_s),
        ("delay's standard error", fit.delay_s_std),
        ("R^2", fit.r_squared),
        ("rms residual", total_rms),
        ("rise time", fit.rise_time_s),
        (
            "minimum turning radius",
            fit.min_turn_radius_m.unwrap_or(0.0),
        ),
    ]
    .iter()
    .filter(|(_, v)| !v.is_finite())
    .map(|(n, v)| format!("{n} = {v}"))
    .collect();
    if !bad.is_empty() {
        return Err(SysIdError::NonFinite(bad.join(", ")));
    }
    let held = |t: f64| p.u0 + p.du[p.tu.partition_point(|&s| s <= t).max(1) - 1];
    let series = FitSeries {
        time_s: p.ty.clone(),
        input: p.ty.iter().map(|&t| held(t)).collect(),
        measured: p.y.clone(),
        fitted: f.fitted.clone(),
    };
    Ok(SysIdOutcome { fit, series })
}

/// The steps in words, for a figure's title: "a 90-degree clockwise turn", "2 steps
/// (+90, -45 degrees)", "a +20 % tail-command step".
pub fn describe_steps(fit: &SysIdFit) -> String {
    let num = |v: f64| {
        if (v - v.round()).abs() < 0.05 {
            format!("{:.0}", v)
        } else {
            format!("{v:.1}")
        }
    };
    let value = |a: f64| match fit.input {
        InputKind::ReferenceHeading => a.to_degrees(),
        InputKind::ReferenceRate => a.to_degrees(),
        InputKind::TailCommand => a,
    };
    let unit = match fit.input {
        InputKind::ReferenceHeading => "degrees",
        InputKind::ReferenceRate => "deg/s",
        InputKind::TailCommand => "%",
    };
    match fit.steps.as_slice() {
        [s] => match fit.input {
            InputKind::ReferenceHeading => format!(
                "a {}-degree {} turn",
                num(value(s.amplitude).abs()),
                if s.amplitude > 0.0 {
                    "clockwise"
                } else {
                    "counter-clockwise"
                }
            ),
            InputKind::ReferenceRate => {
                format!("a {}-deg/s heading-rate step", num(value(s.amplitude)))
            }
            InputKind::TailCommand => format!("a {} % tail-command step", num(s.amplitude)),
        },
        steps => format!(
            "{} steps ({} {unit})",
            steps.len(),
            steps
                .iter()
                .map(|s| {
                    let v = value(s.amplitude);
                    format!("{}{}", if v < 0.0 { "-" } else { "+" }, num(v.abs()))
                })
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

#[cfg(test)]
mod tests;
