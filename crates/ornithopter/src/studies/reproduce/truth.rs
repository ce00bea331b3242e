//! The data of `reproduce`'s truth chapter.
