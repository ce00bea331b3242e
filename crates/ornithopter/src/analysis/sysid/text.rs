//! The text report of a heading-model fit, as every front end prints it.

use std::fmt::Write as _;

use super::{InputKind, SysIdFit};

/// A value of the input's unit in the unit a user reads.
fn input_shown(kind: InputKind, v: f64) -> String {
    match kind {
        InputKind::ReferenceHeading => format!("{:+.3} deg", v.to_degrees()),
        InputKind::ReferenceRate => format!("{:+.3} deg/s", v.to_degrees()),
        InputKind::TailCommand => format!("{v:+.3} %"),
    }
}

/// A standard error: four decimals, or two significant digits when smaller.
fn sd(v: f64) -> String {
    if v >= 1e-4 || v == 0.0 {
        format!("{v:.4}")
    } else {
        format!("{v:.1e}")
    }
}

/// The fit as the text report a user reads: the parameters with their standard errors,
/// the quality of the fit, every step, the rise time and the turning radius.
pub fn fit_text(f: &SysIdFit) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "model   : {} (segment {:.3} to {:.3} s, {} measured and {} input samples)",
        f.model, f.segment_t0_s, f.segment_t1_s, f.samples, f.input_samples
    );
    if f.input == InputKind::TailCommand {
        let _ = writeln!(
            s,
            "K       = {:.5} +- {} rad/s per % ({:.4} +- {} deg/s per %)",
            f.k,
            sd(f.k_std),
            f.k.to_degrees(),
            sd(f.k_std.to_degrees())
        );
    } else {
        let _ = writeln!(s, "K       = {:.4} +- {}", f.k, sd(f.k_std));
    }
    let _ = writeln!(s, "R       = {:.4} +- {} s", f.r_s, sd(f.r_s_std));
    if let (true, Some([lo, hi]), Some(max)) =
        (f.delay_fitted, f.delay_ci95_s, f.delay_search_max_s)
    {
        let _ = writeln!(
            s,
            "delay   = {:.4} +- {} s (95 % interval {lo:.4} to {hi:.4} s; searched 0 to {max:.3} s)",
            f.delay_s,
            sd(f.delay_s_std)
        );
    }
    let (rms, unit) = match (f.rms_residual_rad, f.rms_residual_radps) {
        (Some(r), _) => (r, "rad"),
        (_, Some(r)) => (r, "rad/s"),
        _ => (f64::NAN, ""),
    };
    let _ = writeln!(
        s,
        "fit     : R^2 = {:.5}, RMS residual {rms:.4} {unit} = {:.2} % of the step's settled response ({} above {:.0} %)",
        f.r_squared,
        100.0 * f.rms_residual_fraction,
        if f.poor_fit { "POOR:" } else { "poor" },
        100.0 * f.poor_fit_threshold
    );
    for (i, st) in f.steps.iter().enumerate() {
        let _ = writeln!(
            s,
            "step {:<3}: {} at {:.3} s, held {:.3} s ({} samples), RMS residual {:.2} % of its response",
            i + 1,
            input_shown(f.input, st.amplitude),
            st.time_s,
            st.hold_s,
            st.samples,
            100.0 * st.rms_residual_fraction
        );
    }
    let _ = writeln!(
        s,
        "rise time 10-90 %: {:.3} s (model R ln 9)",
        f.rise_time_s
    );
    if let Some(m) = f.measured_rise_time_s {
        let _ = writeln!(s, "rise time 10-90 %: {m:.3} s (read off the samples)");
    }
    if let (Some(v), Some(r)) = (f.speed_mps, f.min_turn_radius_m) {
        let _ = writeln!(
            s,
            "min turning radius at {v:.2} m/s: {r:.3} m (v t_rise / |step|)"
        );
    }
    for n in &f.notes {
        let _ = writeln!(s, "note    : {n}");
    }
    s
}
