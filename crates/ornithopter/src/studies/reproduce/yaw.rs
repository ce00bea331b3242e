//! The data of `reproduce`'s yaw chapter.
