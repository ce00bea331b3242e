//! The data of `reproduce`'s sagittal chapter.
