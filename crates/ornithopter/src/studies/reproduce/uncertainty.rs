//! The data of `reproduce`'s uncertainty chapter.
