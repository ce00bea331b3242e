//! PI airspeed hold: the PID counterpart for speed tasks.

use crate::control::ControlError;

use crate::control::Controller;
use crate::models::sagittal::SagittalState;

/// PI control of airspeed around a feed-forward duty, with clamping anti-windup. The
/// sign assumes more duty gives more speed, which holds on the low-duty branch of the
/// bundled model's trim curve (below about 82 %).
#[derive(Debug, Clone, PartialEq)]
pub struct PiAirspeedHold {
    /// Airspeed set-point, m/s.
    pub target_mps: f64,
    /// Feed-forward duty, percent.
    pub trim_duty_pct: f64,
    /// Proportional gain, percent per (m/s). Default 150.
    pub kp_pct_per_mps: f64,
    /// Integral gain, percent per (m/s s). Default 150.
    pub ki_pct_per_m: f64,
    integral_m: f64,
    last_t_s: Option<f64>,
}

impl PiAirspeedHold {
    /// A hold of `target_mps` with the default gains.
    pub fn new(target_mps: f64, trim_duty_pct: f64) -> Self {
        Self {
            target_mps,
            trim_duty_pct,
            kp_pct_per_mps: 150.0,
            ki_pct_per_m: 150.0,
            integral_m: 0.0,
            last_t_s: None,
        }
    }
}

impl Controller for PiAirspeedHold {
    fn duty_pct(&mut self, t_s: f64, s: &SagittalState) -> Result<f64, ControlError> {
        let err = self.target_mps - s.airspeed_mps();
        let dt = self.last_t_s.map_or(0.0, |t0| (t_s - t0).max(0.0));
        self.last_t_s = Some(t_s);
        let out = |i: f64| self.trim_duty_pct + self.kp_pct_per_mps * err + self.ki_pct_per_m * i;
        let cand = self.integral_m + err * dt;
        let o = out(cand);
        if (0.0..=100.0).contains(&o) || (o > 100.0 && err < 0.0) || (o < 0.0 && err > 0.0) {
            self.integral_m = cand;
        }
        Ok(out(self.integral_m))
    }
}
