//! The flights, tables and rows behind `reproduce`'s chapters: each chapter's data is
//! computed here (physics, set-ups, CSV rows with their units), so a front end only draws
//! and writes it. The figures themselves are drawn above the library (the plot crate).

pub mod body3d;
pub mod cells;
pub mod control;
pub mod index;
pub mod lab;
pub mod sagittal;
pub mod truth;
pub mod uncertainty;
pub mod yaw;
