//! The data of `reproduce`'s lab chapter.
