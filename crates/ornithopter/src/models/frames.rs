//! Coordinate frames as types, so a body-frame vector cannot be added to a world-frame
//! one by mistake.
//!
//! [`World`]: x forward (horizontal), z up. [`Body`]: x_b along the body axis, z_b down
//! through the belly. The body is pitched nose-up by `theta` relative to the world.

use std::marker::PhantomData;
use std::ops::{Add, Neg, Sub};

use crate::models::sagittal::AeroForces;

/// Marker for a coordinate frame.
pub trait Frame: Copy {}

/// The world (inertial) frame: x forward, z up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct World;
/// The body frame: x_b forward along the body, z_b down.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body;
impl Frame for World {}
impl Frame for Body {}

/// A vector in the sagittal plane, in frame `F`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneVector<F: Frame> {
    /// Component along the frame's x axis.
    pub x: f64,
    /// Component along the frame's z axis (up for [`World`], down for [`Body`]).
    pub z: f64,
    frame: PhantomData<F>,
}

impl<F: Frame> PlaneVector<F> {
    /// A vector from its components in frame `F`.
    pub fn new(x: f64, z: f64) -> Self {
        Self {
            x,
            z,
            frame: PhantomData,
        }
    }
    /// Euclidean norm.
    pub fn norm(&self) -> f64 {
        self.x.hypot(self.z)
    }
}

impl<F: Frame> Add for PlaneVector<F> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self::new(self.x + o.x, self.z + o.z)
    }
}
impl<F: Frame> Sub for PlaneVector<F> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Self::new(self.x - o.x, self.z - o.z)
    }
}
impl<F: Frame> Neg for PlaneVector<F> {
    type Output = Self;
    fn neg(self) -> Self {
        Self::new(-self.x, -self.z)
    }
}

/// The body's attitude: a rotation between [`Body`] and [`World`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Attitude {
    /// Pitch, nose-up positive, rad.
    pub theta_rad: f64,
}

impl Attitude {
    /// Expresses a body-frame vector in the world frame.
    pub fn to_world(&self, v: PlaneVector<Body>) -> PlaneVector<World> {
        let (s, c) = self.theta_rad.sin_cos();
        PlaneVector::new(v.x * c + v.z * s, v.x * s - v.z * c)
    }
    /// Expresses a world-frame vector in the body frame.
    pub fn to_body(&self, v: PlaneVector<World>) -> PlaneVector<Body> {
        let (s, c) = self.theta_rad.sin_cos();
        PlaneVector::new(v.x * c + v.z * s, v.x * s - v.z * c)
    }
}

/// The aerodynamic force as a body-frame vector (thrust on +x_b, lift on -z_b).
pub fn aero_force_body(f: &AeroForces) -> PlaneVector<Body> {
    PlaneVector::new(f.thrust_n, -f.lift_n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn val_rotation_round_trip_and_lift_points_up_when_level() {
        let att = Attitude { theta_rad: 0.9 };
        let v = PlaneVector::<Body>::new(0.3, -0.7);
        let back = att.to_body(att.to_world(v));
        assert!((back.x - v.x).abs() < 1e-12 && (back.z - v.z).abs() < 1e-12);
        let level = Attitude { theta_rad: 0.0 };
        let lift = level.to_world(aero_force_body(&AeroForces {
            thrust_n: 0.0,
            lift_n: 1.0,
            moment_nm: 0.0,
        }));
        assert!((lift.z - 1.0).abs() < 1e-12 && lift.x.abs() < 1e-12);
    }
}
