//! Controllers. A sagittal controller outputs the wing-drive duty cycle; the yaw-plane
//! guidance outputs a desired heading.
//!
//! A controller is one trait with one method, [`Controller::duty_pct`]. The simulator
//! calls it at the control rate, holds its output until the next call, and saturates
//! it to the physical range 0 to 100 %.

pub mod airspeed;
pub mod guidance;
pub mod lqr;
pub mod mpc;

use thiserror::Error;

use crate::models::sagittal::SagittalState;

/// Errors a controller may raise.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ControlError {
    /// The controller's settings are invalid.
    #[error("invalid controller setting: {0}")]
    InvalidSetting(String),
    /// The controller could not compute an output (e.g. an optimiser failed).
    #[error("controller failed at t = {t_s} s: {reason}")]
    Failed {
        /// Time of the failure, s.
        t_s: f64,
        /// What went wrong.
        reason: String,
    },
}

/// A sagittal-plane controller: state in, duty cycle out.
pub trait Controller {
    /// The commanded wing-drive duty cycle at time `t_s`, percent. Values outside
    /// 0 to 100 are saturated by the simulator (and counted); NaN is an error.
    fn duty_pct(&mut self, t_s: f64, state: &SagittalState) -> Result<f64, ControlError>;
}

impl<F> Controller for F
where
    F: FnMut(f64, &SagittalState) -> f64,
{
    fn duty_pct(&mut self, t_s: f64, state: &SagittalState) -> Result<f64, ControlError> {
        Ok(self(t_s, state))
    }
}

/// Open loop at a constant duty cycle (the report's Chapter 3 flights).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstantDuty {
    /// Duty cycle, percent.
    pub duty_pct: f64,
}

impl Controller for ConstantDuty {
    fn duty_pct(&mut self, _t_s: f64, _s: &SagittalState) -> Result<f64, ControlError> {
        Ok(self.duty_pct)
    }
}

/// Open loop on a schedule of `(time, duty)` points: the duty of the latest point at or
/// before `t`, or the first point's duty before it.
#[derive(Debug, Clone, PartialEq)]
pub struct ScheduledDuty {
    points: Vec<(f64, f64)>,
}

impl ScheduledDuty {
    /// A schedule of `(t_s, duty_pct)` points with strictly increasing times.
    pub fn new(points: Vec<(f64, f64)>) -> Result<Self, ControlError> {
        if points.is_empty() {
            return Err(ControlError::InvalidSetting(
                "a duty schedule needs at least one point".into(),
            ));
        }
        for w in points.windows(2) {
            if w[1].0 <= w[0].0 {
                return Err(ControlError::InvalidSetting(format!(
                    "schedule times must increase strictly ({} s then {} s)",
                    w[0].0, w[1].0
                )));
            }
        }
        if points.iter().any(|p| !(p.0.is_finite() && p.1.is_finite())) {
            return Err(ControlError::InvalidSetting(
                "schedule values must be finite".into(),
            ));
        }
        Ok(Self { points })
    }
}

impl Controller for ScheduledDuty {
    fn duty_pct(&mut self, t_s: f64, _s: &SagittalState) -> Result<f64, ControlError> {
        let i = self.points.partition_point(|p| p.0 <= t_s);
        Ok(self.points[i.saturating_sub(1)].1)
    }
}

/// PID altitude hold around a feed-forward duty cycle, the scheme of the H2Bird's
/// predecessors (report Section 1.1). The derivative acts on the measured climb rate,
/// so a set-point step gives no derivative kick; the integrator stops growing while
/// the output is saturated (anti-windup by clamping).
#[derive(Debug, Clone, PartialEq)]
pub struct PidAltitudeHold {
    /// Altitude set-point, m.
    pub target_z_m: f64,
    /// Feed-forward duty (e.g. the trim duty), percent. Default 85.
    pub trim_duty_pct: f64,
    /// Proportional gain, percent per m. Default 40.
    pub kp_pct_per_m: f64,
    /// Integral gain, percent per (m s). Default 0.3 (the feed-forward carries the trim,
    /// so the integrator only removes model error, slowly, without winding up).
    pub ki_pct_per_m_s: f64,
    /// Derivative gain on climb rate, percent per (m/s). Default 60.
    pub kd_pct_per_mps: f64,
    integral_m_s: f64,
    last_t_s: Option<f64>,
}

impl PidAltitudeHold {
    /// A PID hold of `target_z_m` with the default gains.
    pub fn new(target_z_m: f64, trim_duty_pct: f64) -> Self {
        Self {
            target_z_m,
            trim_duty_pct,
            kp_pct_per_m: 40.0,
            ki_pct_per_m_s: 0.3,
            kd_pct_per_mps: 60.0,
            integral_m_s: 0.0,
            last_t_s: None,
        }
    }

    /// Replaces the gains.
    pub fn with_gains(
        mut self,
        kp_pct_per_m: f64,
        ki_pct_per_m_s: f64,
        kd_pct_per_mps: f64,
    ) -> Self {
        self.kp_pct_per_m = kp_pct_per_m;
        self.ki_pct_per_m_s = ki_pct_per_m_s;
        self.kd_pct_per_mps = kd_pct_per_mps;
        self
    }
}

impl Controller for PidAltitudeHold {
    fn duty_pct(&mut self, t_s: f64, s: &SagittalState) -> Result<f64, ControlError> {
        let err_m = self.target_z_m - s.z_m;
        let (_, climb_mps) = s.world_velocity_mps();
        let dt = self.last_t_s.map_or(0.0, |t0| (t_s - t0).max(0.0));
        self.last_t_s = Some(t_s);
        let unsat = |i: f64| {
            self.trim_duty_pct + self.kp_pct_per_m * err_m + self.ki_pct_per_m_s * i
                - self.kd_pct_per_mps * climb_mps
        };
        let candidate = self.integral_m_s + err_m * dt;
        let out = unsat(candidate);
        // Clamp anti-windup: integrate only while it does not drive further into a limit.
        if (0.0..=100.0).contains(&out)
            || (out > 100.0 && err_m < 0.0)
            || (out < 0.0 && err_m > 0.0)
        {
            self.integral_m_s = candidate;
        }
        Ok(unsat(self.integral_m_s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn val_schedule_holds_the_latest_point() {
        let mut s = ScheduledDuty::new(vec![(0.0, 70.0), (2.0, 90.0)]).unwrap();
        let st = SagittalState::default();
        assert_eq!(s.duty_pct(-1.0, &st).unwrap(), 70.0);
        assert_eq!(s.duty_pct(1.999, &st).unwrap(), 70.0);
        assert_eq!(s.duty_pct(2.0, &st).unwrap(), 90.0);
        assert!(ScheduledDuty::new(vec![(1.0, 70.0), (1.0, 80.0)]).is_err());
    }

    #[test]
    fn val_pid_pushes_duty_up_below_the_target() {
        let mut pid = PidAltitudeHold::new(1.0, 85.0);
        let st = SagittalState::default();
        let d0 = pid.duty_pct(0.0, &st).unwrap();
        assert!((d0 - (85.0 + 40.0)).abs() < 1e-12);
        let d1 = pid.duty_pct(1.0, &st).unwrap();
        // Saturated high and still below target: the integrator must not wind up.
        assert_eq!(d1, d0);
    }
}
