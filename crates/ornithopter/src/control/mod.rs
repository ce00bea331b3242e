//! Controllers. A sagittal controller outputs the wing-drive duty cycle; the yaw-plane
//! guidance outputs a desired heading.

pub mod guidance;
