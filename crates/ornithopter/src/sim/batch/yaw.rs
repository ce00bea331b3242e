//! A batch of yaw-plane vehicles ([`crate::models::yaw`]: heading lag plus Dubins car),
//! stepped together: each state component in its own contiguous array, one exact step
//! of the inner clock for every vehicle still flying. The 2-D window studies fly their
//! Monte Carlo launches on it.
//!
//! The step is [`YawBatch::step_one`], the window study's inlined exact step: the
//! unsaturated heading relaxation by a precomputed decay factor (no `exp` a step), the
//! saturated case by [`YawModel::heading_after`], and the chord of the arc. A vehicle in
//! the batch follows exactly (bit for bit) the path the same step gives one vehicle at a
//! time; the arithmetic is libm's, so there is no fast path to choose.

use crate::models::yaw::HeadingModel;
use crate::models::yaw::TurnLimit;
use crate::models::yaw::YawModel;
use crate::models::yaw::YawModelError;
use crate::models::yaw::YawState;

/// The per-vehicle constants of one exact step (from the vehicle's speed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct YawStepConstants {
    /// The vehicle's model (heading lag, speed, turn-rate limit).
    pub model: YawModel,
    /// Heading gap below which the lag does not saturate, rad (`max_rate * R`).
    pub sat_gap_rad: f64,
    /// Distance flown in one step, m.
    pub step_len_m: f64,
    /// Step, s (`1 / step_hz`).
    pub dt_s: f64,
    /// `exp(-1 / (step_hz R))`: the unsaturated lag's decay over one step.
    pub decay: f64,
}

impl YawStepConstants {
    /// The constants of a vehicle flying at `speed_mps` with the heading lag `heading`
    /// and the turn limit `limit`, stepped at `step_hz`. Checks every parameter.
    pub fn new(
        heading: HeadingModel,
        limit: TurnLimit,
        speed_mps: f64,
        step_hz: f64,
    ) -> Result<Self, YawModelError> {
        YawModel::new(heading, speed_mps, limit)?;
        if !(step_hz.is_finite() && step_hz > 0.0) {
            return Err(YawModelError::InvalidParameter {
                name: "step_hz",
                value: step_hz,
                expected: "a positive rate in Hz",
            });
        }
        Ok(Self::new_unchecked(heading, limit, speed_mps, step_hz))
    }

    /// [`Self::new`] without the checks (for parameters checked by the caller).
    #[inline]
    pub fn new_unchecked(
        heading: HeadingModel,
        limit: TurnLimit,
        speed_mps: f64,
        step_hz: f64,
    ) -> Self {
        let max_rate = limit.max_rate_radps(speed_mps);
        let dt_s = 1.0 / step_hz;
        Self {
            model: YawModel {
                heading,
                speed_mps,
                max_rate_radps: max_rate,
            },
            sat_gap_rad: max_rate * heading.r_s,
            step_len_m: speed_mps * dt_s,
            dt_s,
            decay: (-1.0 / (step_hz * heading.r_s)).exp(),
        }
    }
}

/// Yaw-plane vehicles in a structure of arrays: positions, headings and held heading
/// commands, each vehicle with its own speed.
#[derive(Debug, Clone)]
pub struct YawBatch {
    constants: Vec<YawStepConstants>,
    x_m: Vec<f64>,
    y_m: Vec<f64>,
    heading_rad: Vec<f64>,
    command_rad: Vec<f64>,
    flying: Vec<usize>,
}

impl YawBatch {
    /// A batch of vehicles, each with its step constants, initial state and initial
    /// heading command (rad); all flying.
    pub fn new(vehicles: &[(YawStepConstants, YawState, f64)]) -> Self {
        Self {
            constants: vehicles.iter().map(|v| v.0).collect(),
            x_m: vehicles.iter().map(|v| v.1.x_m).collect(),
            y_m: vehicles.iter().map(|v| v.1.y_m).collect(),
            heading_rad: vehicles.iter().map(|v| v.1.heading_rad).collect(),
            command_rad: vehicles.iter().map(|v| v.2).collect(),
            flying: (0..vehicles.len()).collect(),
        }
    }

    /// Number of vehicles (flying or retired).
    pub fn len(&self) -> usize {
        self.x_m.len()
    }

    /// Whether the batch holds no vehicle.
    pub fn is_empty(&self) -> bool {
        self.x_m.is_empty()
    }

    /// Number of vehicles still flying.
    pub fn flying(&self) -> usize {
        self.flying.len()
    }

    /// The heading command vehicle `i` holds from the next step on, rad.
    pub fn set_command(&mut self, i: usize, command_rad: f64) {
        self.command_rad[i] = command_rad;
    }

    /// The heading command vehicle `i` holds, rad.
    pub fn command_rad(&self, i: usize) -> f64 {
        self.command_rad[i]
    }

    /// Vehicle `i`'s state.
    pub fn state(&self, i: usize) -> YawState {
        YawState {
            x_m: self.x_m[i],
            y_m: self.y_m[i],
            heading_rad: self.heading_rad[i],
        }
    }

    /// Stops stepping vehicle `i` (its flight ended); its state stays as it is.
    pub fn retire(&mut self, i: usize) {
        self.flying.retain(|&j| j != i);
    }

    /// Steps only the vehicles in `flying` from now on (indices in increasing order; a
    /// driver that keeps its own list of flights still flying hands it over after each
    /// pass instead of retiring them one by one).
    pub fn set_flying(&mut self, flying: &[usize]) {
        self.flying.clear();
        self.flying
            .extend(flying.iter().copied().filter(|&i| i < self.x_m.len()));
    }

    /// One step for every vehicle still flying, each with its held command.
    pub fn step(&mut self) {
        for &i in &self.flying {
            let s = YawState {
                x_m: self.x_m[i],
                y_m: self.y_m[i],
                heading_rad: self.heading_rad[i],
            };
            let n = Self::step_one(&self.constants[i], &s, self.command_rad[i]);
            self.x_m[i] = n.x_m;
            self.y_m[i] = n.y_m;
            self.heading_rad[i] = n.heading_rad;
        }
    }

    /// The exact step of one vehicle from `s` with `command_rad` held.
    #[inline]
    pub fn step_one(c: &YawStepConstants, s: &YawState, command_rad: f64) -> YawState {
        let target = c.model.heading.k * command_rad;
        let gap = target - s.heading_rad;
        let th1 = if gap.abs() <= c.sat_gap_rad {
            target - gap * c.decay
        } else {
            c.model.heading_after(s.heading_rad, command_rad, c.dt_s)
        };
        let half = 0.5 * (th1 - s.heading_rad);
        let chord = if half.abs() < 1e-2 {
            c.step_len_m * (1.0 - half * half * (1.0 / 6.0))
        } else {
            c.step_len_m * half.sin() / half
        };
        let (sm, cm) = (s.heading_rad + half).sin_cos();
        YawState {
            x_m: s.x_m + chord * sm,
            y_m: s.y_m + chord * cm,
            heading_rad: th1,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn constants(speed_mps: f64) -> YawStepConstants {
        YawStepConstants::new(
            HeadingModel::default(),
            TurnLimit::default(),
            speed_mps,
            300.0,
        )
        .unwrap()
    }

    #[test]
    fn val_batch_steps_equal_one_vehicle_steps_bit_for_bit() {
        let starts: Vec<_> = (0..7)
            .map(|i| {
                let s = YawState {
                    x_m: 0.1 * i as f64,
                    y_m: -0.2 * i as f64,
                    heading_rad: 0.3 * i as f64 - 1.0,
                };
                // Commands far from the heading saturate the lag; near it they do not.
                (constants(0.8 + 0.1 * i as f64), s, 2.0 - 0.6 * i as f64)
            })
            .collect();
        let mut batch = YawBatch::new(&starts);
        let mut one: Vec<YawState> = starts.iter().map(|v| v.1).collect();
        for k in 0..600 {
            if k == 300 {
                batch.retire(3);
                batch.set_command(5, -0.4);
            }
            batch.step();
            for (i, s) in one.iter_mut().enumerate() {
                if k >= 300 && i == 3 {
                    continue;
                }
                let cmd = if k >= 300 && i == 5 {
                    -0.4
                } else {
                    starts[i].2
                };
                *s = YawBatch::step_one(&starts[i].0, s, cmd);
            }
        }
        for (i, s) in one.iter().enumerate() {
            assert_eq!(batch.state(i), *s, "vehicle {i}");
        }
        assert_eq!(batch.flying(), 6);
        // The step follows the model's exact discretisation to rounding.
        let c = constants(1.2);
        let s0 = YawState::default();
        let a = YawBatch::step_one(&c, &s0, 0.5);
        let b = c.model.step(&s0, 0.5, c.dt_s);
        assert!((a.x_m - b.x_m).abs() < 1e-15 && (a.heading_rad - b.heading_rad).abs() < 1e-15);
    }

    #[test]
    fn regress_bad_step_rate_is_refused() {
        let e = YawStepConstants::new(HeadingModel::default(), TurnLimit::default(), 1.0, 0.0);
        assert!(e.is_err());
    }
}
