//! The virtual labs (layer 7): the documented generators of the bundled, reconstructed
//! data sets, a virtual wind tunnel and motion-capture arena that write raw logs for the
//! pipeline, the blade-element truth's lab, and how the calibrated model compares with
//! that truth.

pub mod lab_files;
pub mod reconstruct;
pub mod reconstruct_files;
pub mod truth_lab;
pub mod virtual_lab;
pub mod yaw_reconstruction;
