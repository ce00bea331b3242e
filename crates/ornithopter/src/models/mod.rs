//! Models (layer 2): the physics, with no I/O and no knowledge of files, studies or
//! controllers.
//!
//! - [`aero`]: look-up tables of thrust, lift and pitch moment over duty cycle, angle of
//!   attack and airspeed, their interpolation and out-of-grid policies, and the report's
//!   free-flight corrections as ordered, recorded steps.
//! - [`sagittal`]: the sagittal rigid body of the report's equation 1.1.
//! - [`body3d`]: the combined 3-D body; [`frames`]: the frames and their conversions.
//! - [`yaw`]: the first-order heading model (1.2) and the Dubins car (1.3).
//! - [`wind`]: steady wind, 1-cosine gusts and Dryden turbulence.
//! - [`truth`]: the blade-element H2Bird used as the virtual lab's physics truth.
//! - [`vehicle`]: the one vehicle interface the loop, trim, linearisation, controller
//!   design and studies take, implemented by the sagittal and the 3-D body.

pub mod aero;
pub mod body3d;
pub mod frames;
pub mod reference;
pub mod sagittal;
pub mod truth;
pub mod vehicle;
pub mod wind;
pub mod yaw;

pub use vehicle::Vehicle;
