//! Ground-station guidance of the yaw-plane loop (report Figure 1.5, "External Control
//! Loop - 10 Hz"): a pinhole camera, pose estimation from an image without depth, and
//! a P-D law that turns the image error into a desired heading.
//!
//! Angles follow the report's heading convention (from world +y, clockwise positive,
//! see [`crate::models::yaw`]). An *image angle* is the angle of a ray off the
//! optical axis, positive towards the image's right (which is clockwise seen from
//! above, because the camera looks along the floor plane).

/// A pinhole camera in the floor plane. Only the horizontal image coordinate matters in
/// the yaw plane; the vertical resolution is kept for completeness of the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Centre of projection, world x, m.
    pub x_m: f64,
    /// Centre of projection, world y, m.
    pub y_m: f64,
    /// Direction of the optical axis (report heading convention), rad.
    pub heading_rad: f64,
    /// Full horizontal field of view, rad.
    pub hfov_rad: f64,
    /// Image width, pixels.
    pub width_px: u32,
    /// Image height, pixels.
    pub height_px: u32,
}

impl Camera {
    /// Focal length in pixels, `(width / 2) / tan(hfov / 2)`.
    pub fn focal_px(&self) -> f64 {
        0.5 * self.width_px as f64 / (0.5 * self.hfov_rad).tan()
    }

    /// Principal point column, pixels.
    pub fn centre_px(&self) -> f64 {
        0.5 * self.width_px as f64
    }

    /// Camera-frame coordinates of a world point: (depth along the axis, offset to the
    /// image's right), m.
    #[inline]
    pub fn to_camera(&self, x_m: f64, y_m: f64) -> (f64, f64) {
        let (s, c) = self.heading_rad.sin_cos();
        let dx = x_m - self.x_m;
        let dy = y_m - self.y_m;
        // Forward (sin, cos); right of forward is the clockwise normal (cos, -sin).
        (dx * s + dy * c, dx * c - dy * s)
    }

    /// Image column of a world point, pixels (may lie outside the image); `None`
    /// behind the camera.
    #[inline]
    pub fn project_px(&self, x_m: f64, y_m: f64) -> Option<f64> {
        let (depth, right) = self.to_camera(x_m, y_m);
        (depth > 1e-9).then(|| self.centre_px() + self.focal_px() * right / depth)
    }

    /// Whether a column lies on the sensor.
    #[inline]
    pub fn column_in_image(&self, u_px: f64) -> bool {
        (0.0..=self.width_px as f64).contains(&u_px)
    }

    /// Whether a world point is inside the horizontal field of view and in front.
    pub fn sees(&self, x_m: f64, y_m: f64) -> bool {
        self.project_px(x_m, y_m)
            .is_some_and(|u| self.column_in_image(u))
    }

    /// Image angle of a column, rad.
    #[inline]
    pub fn image_angle_rad(&self, u_px: f64) -> f64 {
        ((u_px - self.centre_px()) / self.focal_px()).atan()
    }
}

/// What the ground station knows of the vehicle from one image: a ray, not a point.
/// Depth is unobservable with one camera, which is the report's explanation of the
/// weaker success at the edges of the view (Section 5.2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseEstimate {
    /// Image angle of the vehicle, rad.
    pub image_angle_rad: f64,
    /// World heading of the ray from the camera to the vehicle, rad.
    pub ray_heading_rad: f64,
    /// Capture time of the image, s.
    pub capture_time_s: f64,
}

/// Pose estimation from a detected column.
pub fn estimate_pose(camera: &Camera, u_px: f64, capture_time_s: f64) -> PoseEstimate {
    let a = camera.image_angle_rad(u_px);
    PoseEstimate {
        image_angle_rad: a,
        ray_heading_rad: camera.heading_rad + a,
        capture_time_s,
    }
}

/// P-D guidance law on the image error.
///
/// The target is the window's approach line (through the window centre along its
/// normal). Its image angle depends on depth unless the camera sits on that line, so
/// the station takes it at an assumed range, `reference_image_angle_rad`. The error
/// `e = alpha_vehicle - alpha_ref` drives
///
/// ```text
/// theta_d = theta_approach + s (Kp e + Kd de/dt),   |theta_d - theta_approach| <= max
/// ```
///
/// where `s = +-1` maps "right in the image" to the turn that brings the vehicle back
/// to the line (+1 for a camera that faces the approaching vehicle). The same image
/// error gives the same command at any depth: the law has no notion of depth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PdGuidance {
    /// Proportional gain, rad of heading per rad of image error.
    pub kp: f64,
    /// Derivative gain, s.
    pub kd_s: f64,
    /// Heading that flies along the approach line through the window, rad.
    pub approach_heading_rad: f64,
    /// Largest heading command off the approach heading, rad.
    pub max_command_rad: f64,
    /// Image angle of the approach line at the assumed range, rad.
    pub reference_image_angle_rad: f64,
    /// Sign mapping image error to heading change, +1 or -1.
    pub sign: f64,
    prev: Option<(f64, f64)>,
}

impl PdGuidance {
    /// Builds the law for a camera and an approach line through `(target_x_m,
    /// target_y_m)` with heading `approach_heading_rad`, taking the line's image angle
    /// at `assumed_range_m` in front of the target.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        camera: &Camera,
        kp: f64,
        kd_s: f64,
        target_x_m: f64,
        target_y_m: f64,
        approach_heading_rad: f64,
        assumed_range_m: f64,
        max_command_rad: f64,
    ) -> Self {
        let (sa, ca) = approach_heading_rad.sin_cos();
        // A point on the approach line, `assumed_range_m` before the target.
        let px = target_x_m - assumed_range_m * sa;
        let py = target_y_m - assumed_range_m * ca;
        let (depth, right) = camera.to_camera(px, py);
        let reference_image_angle_rad = right.atan2(depth);
        let (sc, cc) = camera.heading_rad.sin_cos();
        // Camera right (cos, -sin) against the approach line's right (cos, -sin).
        let dot = cc * ca + sc * sa;
        let sign = if dot <= 0.0 { 1.0 } else { -1.0 };
        Self {
            kp,
            kd_s,
            approach_heading_rad,
            max_command_rad,
            reference_image_angle_rad,
            sign,
            prev: None,
        }
    }

    /// The same law with its reference image angle and sign given directly, for an
    /// image axis other than the horizontal one (the 3-D window study's vertical loop,
    /// whose output is a duty cycle around its trim: `approach_heading_rad` is then the
    /// output's centre value and `max_command_rad` its largest offset, in the output's
    /// unit).
    pub fn with_reference(
        kp: f64,
        kd_s: f64,
        approach_heading_rad: f64,
        max_command_rad: f64,
        reference_image_angle_rad: f64,
        sign: f64,
    ) -> Self {
        Self {
            kp,
            kd_s,
            approach_heading_rad,
            max_command_rad,
            reference_image_angle_rad,
            sign,
            prev: None,
        }
    }

    /// Forgets the previous error (start of a flight).
    pub fn reset(&mut self) {
        self.prev = None;
    }

    /// The desired heading from a pose estimate, rad. The derivative is the difference
    /// of the last two errors over their capture times (zero on the first update).
    pub fn update(&mut self, pose: &PoseEstimate) -> f64 {
        let e = pose.image_angle_rad - self.reference_image_angle_rad;
        let de = match self.prev {
            Some((e0, t0)) if pose.capture_time_s > t0 => (e - e0) / (pose.capture_time_s - t0),
            _ => 0.0,
        };
        self.prev = Some((e, pose.capture_time_s));
        let off = (self.sign * (self.kp * e + self.kd_s * de))
            .clamp(-self.max_command_rad, self.max_command_rad);
        self.approach_heading_rad + off
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn camera() -> Camera {
        Camera {
            x_m: 0.0,
            y_m: 0.0,
            heading_rad: PI,
            hfov_rad: 60f64.to_radians(),
            width_px: 640,
            height_px: 480,
        }
    }

    #[test]
    fn val_pinhole_projects_field_of_view_edges_to_image_edges() {
        let c = camera();
        // Looking along -y: the image's right is world -x.
        let half = 30f64.to_radians().tan();
        let u_left = c.project_px(2.0 * half, -2.0).unwrap();
        let u_right = c.project_px(-2.0 * half, -2.0).unwrap();
        assert!(
            u_left.abs() < 1e-9 && (u_right - 640.0).abs() < 1e-9,
            "{u_left} {u_right}"
        );
        assert!(c.project_px(0.0, 1.0).is_none());
        assert!((c.image_angle_rad(640.0) - 30f64.to_radians()).abs() < 1e-12);
    }

    #[test]
    fn val_guidance_turns_towards_the_approach_line() {
        let c = camera();
        let mut g = PdGuidance::new(&c, 1.0, 0.0, 0.0, 0.0, 0.0, 2.0, 1.5);
        assert_eq!(g.sign, 1.0);
        assert!(g.reference_image_angle_rad.abs() < 1e-12);
        // Vehicle at +x: must turn to negative headings, by the ray's angle for Kp = 1.
        let u = c.project_px(0.5, -1.0).unwrap();
        let cmd = g.update(&estimate_pose(&c, u, 0.0));
        assert!((cmd + 0.5f64.atan2(1.0)).abs() < 1e-12, "{cmd}");
        // Same ray, twice as far: the same command (no depth).
        g.reset();
        let u2 = c.project_px(1.0, -2.0).unwrap();
        assert!((g.update(&estimate_pose(&c, u2, 0.0)) - cmd).abs() < 1e-12);
    }

    #[test]
    fn val_derivative_term_uses_capture_times() {
        let c = camera();
        let mut g = PdGuidance::new(&c, 0.0, 0.5, 0.0, 0.0, 0.0, 2.0, 1.5);
        let p0 = PoseEstimate {
            image_angle_rad: 0.0,
            ray_heading_rad: PI,
            capture_time_s: 0.0,
        };
        assert_eq!(g.update(&p0), 0.0);
        let p1 = PoseEstimate {
            image_angle_rad: 0.01,
            capture_time_s: 0.1,
            ..p0
        };
        assert!((g.update(&p1) - 0.05).abs() < 1e-12);
    }
}
