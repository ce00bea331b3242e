//! The sagittal simulation loop.
