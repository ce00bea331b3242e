//! `ornithopter yaw ...` (issue 4, in progress).
