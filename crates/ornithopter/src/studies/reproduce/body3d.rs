//! The data of `reproduce`'s body3d chapter.
