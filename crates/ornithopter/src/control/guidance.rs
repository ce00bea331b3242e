//! Yaw-plane work in progress (issue 4).
