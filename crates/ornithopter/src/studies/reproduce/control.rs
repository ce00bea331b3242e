//! The data of `reproduce`'s control chapter.
