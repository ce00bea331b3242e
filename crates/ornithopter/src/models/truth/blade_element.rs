//! Quasi-steady blade-element aerodynamics of the H2Bird's flapping wings, tail,
//! elevator and body (see the module documentation of [`crate::models::truth`]).
//!
//! Frames are the body frame of [`crate::models::sagittal`]: x forward, y right, z
//! down, origin at the centre of mass. The right wing is computed; the left wing is its
//! mirror image, so in sagittal motion the side forces cancel and the x, z forces and
//! the pitch moment double.

use serde::Serialize;

/// The translational-coefficient fits of Dickinson, Lehmann & Sane (1999), *Science*
/// 284:1954, Figure 3 (used again by Sane & Dickinson 2001, *J. Exp. Biol.* 204:2607):
/// `C_L = a + b sin(c alpha - d)`, `C_D = e - f cos(g alpha - h)`, alpha and the phase
/// offsets in degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct QuasiSteadyCoefficients {
    /// Lift fit `[a, b, c, d]`. Default `[0.225, 1.58, 2.13, 7.20]`.
    pub lift: [f64; 4],
    /// Drag fit `[e, f, g, h]`. Default `[1.92, 1.55, 2.04, 9.82]`.
    pub drag: [f64; 4],
    /// Chordwise position of the pitching axis behind the leading edge, fraction of
    /// the chord, `x0` of the rotational coefficient `C_rot = pi (0.75 - x0)` (Sane &
    /// Dickinson 2002, *J. Exp. Biol.* 205:1087, after Fung 1969). Default 0: the
    /// membrane wing twists about its leading-edge spar.
    pub pitch_axis_chords: f64,
}

impl Default for QuasiSteadyCoefficients {
    fn default() -> Self {
        Self {
            lift: [0.225, 1.58, 2.13, 7.20],
            drag: [1.92, 1.55, 2.04, 9.82],
            pitch_axis_chords: 0.0,
        }
    }
}

impl QuasiSteadyCoefficients {
    /// `(C_L, C_D)` at incidence `alpha_rad` in `[0, pi/2]` (flow onto the plate from
    /// either edge: the fits are used symmetrically about 90 degrees).
    #[inline]
    pub fn at(&self, alpha_rad: f64) -> (f64, f64) {
        let a = alpha_rad.to_degrees();
        let l = &self.lift;
        let d = &self.drag;
        (
            l[0] + l[1] * (l[2] * a - l[3]).to_radians().sin(),
            d[0] - d[1] * (d[2] * a - d[3]).to_radians().cos(),
        )
    }

    /// Rotational-circulation coefficient `pi (0.75 - x0)`.
    pub fn rotational(&self) -> f64 {
        std::f64::consts::PI * (0.75 - self.pitch_axis_chords)
    }
}

/// Planform of one wing: a tapered membrane on a leading-edge spar.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WingGeometry {
    /// Spar length from the hinge to the tip, m. Default 0.1275 (26.5 cm span minus a
    /// 1 cm hinge spacing; report Section 1).
    pub length_m: f64,
    /// Chord at the hinge, m. Default 0.075 (ASSUMED, from photographs of the i-Bird).
    pub root_chord_m: f64,
    /// Chord at the tip, m. Default 0.04 (ASSUMED).
    pub tip_chord_m: f64,
    /// Hinge position `[x, z]` relative to the centre of mass, body axes, m. Default
    /// `[0.03, 0.0]` (ASSUMED: spar 3 cm ahead of the centre of mass).
    pub hinge_m: [f64; 2],
    /// Blade elements per wing. Default 8.
    pub elements: usize,
}

impl Default for WingGeometry {
    fn default() -> Self {
        Self {
            length_m: 0.1275,
            root_chord_m: 0.075,
            tip_chord_m: 0.04,
            hinge_m: [0.03, 0.0],
            elements: 8,
        }
    }
}

impl WingGeometry {
    /// Chord at spanwise station `r_m` from the hinge, m.
    #[inline]
    pub fn chord_m(&self, r_m: f64) -> f64 {
        self.root_chord_m + (self.tip_chord_m - self.root_chord_m) * r_m / self.length_m
    }
    /// Area of both wings, m^2.
    pub fn area_both_m2(&self) -> f64 {
        self.length_m * (self.root_chord_m + self.tip_chord_m)
    }
}

/// Wing kinematics: a sinusoidal flap from the crank-rocker drive and a passive
/// feathering (twist) of the membrane that follows the flap velocity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stroke {
    /// Flap amplitude, peak to peak, rad. Default 50 degrees (ASSUMED).
    pub amplitude_rad: f64,
    /// Mean flap angle (dihedral), rad. Default 35 degrees (ASSUMED: the top of the
    /// stroke at 60 degrees, where the clap-fling acts).
    pub mean_rad: f64,
    /// Wing-beat frequency at 50 % duty, Hz. Default 12 (report Section 2.1).
    pub hz_at_50_pct: f64,
    /// Wing-beat frequency at 100 % duty, Hz. Default 20 (report Section 2.1).
    pub hz_at_100_pct: f64,
    /// Feathering amplitude at the hinge, rad. Default 30 degrees (ASSUMED).
    pub feather_root_rad: f64,
    /// Feathering amplitude at the tip, rad. Default 55 degrees (ASSUMED: the membrane
    /// twists more towards the tip).
    pub feather_tip_rad: f64,
    /// Lead of the feathering on the flap velocity, rad. Default 0 (symmetric rotation).
    pub feather_lead_rad: f64,
    /// Clap-fling: increase of the translational force just after the dorsal clap, as a
    /// fraction. Default 0.3 (ASSUMED; Lehmann, Sane & Dickinson 2005, *J. Exp. Biol.*
    /// 208:3075, measured up to 17 % more mean lift from the fling).
    pub fling_gain: f64,
    /// Part of the downstroke the fling lasts, fraction. Default 0.3 (ASSUMED).
    pub fling_fraction: f64,
    /// Flap angle of the closed (still) wings, rad. Default: the mean flap angle.
    pub closed_rad: f64,
}

impl Default for Stroke {
    fn default() -> Self {
        Self {
            amplitude_rad: 50f64.to_radians(),
            mean_rad: 35f64.to_radians(),
            hz_at_50_pct: 12.0,
            hz_at_100_pct: 20.0,
            feather_root_rad: 30f64.to_radians(),
            feather_tip_rad: 55f64.to_radians(),
            feather_lead_rad: 0.0,
            fling_gain: 0.3,
            fling_fraction: 0.3,
            closed_rad: 35f64.to_radians(),
        }
    }
}

impl Stroke {
    /// Wing-beat frequency at a duty cycle, Hz, linear through the report's two values.
    #[inline]
    pub fn frequency_hz(&self, duty_pct: f64) -> f64 {
        self.hz_at_50_pct + (self.hz_at_100_pct - self.hz_at_50_pct) * (duty_pct - 50.0) / 50.0
    }
}

/// A rigid flat plate of the airframe (tail, elevator, body), spanning the y axis.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Plate {
    /// Name, for reports.
    pub name: String,
    /// Area, m^2.
    pub area_m2: f64,
    /// Chord, m.
    pub chord_m: f64,
    /// Quarter-chord point `[x, z]` relative to the centre of mass, body axes, m.
    pub centre_m: [f64; 2],
    /// Incidence against the body x axis, leading edge up positive, rad.
    pub incidence_rad: f64,
    /// Whether the plate sits behind the wings and feels their wake.
    pub in_wake: bool,
}

/// The wings' wake at the tail: momentum theory on the wing force, low-pass filtered
/// over about a wing beat, convected along the local flow.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WakeModel {
    /// Time constant of the wake's response to the wing force, s. Default 0.06 (about
    /// one wing beat; ASSUMED).
    pub time_constant_s: f64,
    /// Wake velocity at the tail in units of the momentum-theory induced velocity at the
    /// wings. Default 1.5 (between 1 at the wings and 2 in the far wake; ASSUMED).
    pub tail_factor: f64,
    /// Radius of the wake tube, m. Default 0.08 (about 0.6 of the semi-span: a
    /// contracted stream tube; ASSUMED).
    pub radius_m: f64,
}

impl Default for WakeModel {
    fn default() -> Self {
        Self {
            time_constant_s: 0.06,
            tail_factor: 1.5,
            radius_m: 0.08,
        }
    }
}

/// Wing state at an instant (right wing; flap angle up positive, feathering leading
/// edge up positive about the spar).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WingPose {
    /// Flap angle, rate and acceleration: rad, rad/s, rad/s^2 (up positive).
    pub flap: [f64; 3],
    /// Feathering `[angle, rate, acceleration]` per unit amplitude (1, 1/s, 1/s^2): an
    /// element's feathering in rad is this times its amplitude
    /// ([`Stroke::feather_root_rad`] to [`Stroke::feather_tip_rad`]).
    pub feather_unit: [f64; 3],
    /// Clap-fling multiplier of the translational force (1 outside the fling).
    pub fling: f64,
}

/// Body-frame loads, `[fx N, fz N, my N m]` (z down, nose-up moment positive).
pub type Loads = [f64; 3];

/// Air velocity relative to a point moving with body velocity `(u, w)` and pitch rate
/// `q` at body position `p = [x, y, z]`: minus the point's velocity.
#[inline]
fn body_point_velocity(u: f64, w: f64, q: f64, p: [f64; 3]) -> [f64; 3] {
    // omega x p with omega = (0, q, 0).
    [u + q * p[2], 0.0, w - q * p[0]]
}

#[inline]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Quasi-steady force on one section of chord `c` and width `dr`: translational
/// (lift and drag of the fits), rotational circulation and added mass.
///
/// `air` is the air velocity relative to the section, `e_s` the span direction, `e_c`
/// the chord direction (leading to trailing edge), `n_low` the normal on the lower
/// surface, `pitch_rate` the section's rotation rate about `e_s`, `normal_accel` the
/// acceleration of the mid-chord along `n_low` relative to the air.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn section_force(
    coef: &QuasiSteadyCoefficients,
    rho: f64,
    c: f64,
    dr: f64,
    air: [f64; 3],
    e_s: [f64; 3],
    e_c: [f64; 3],
    n_low: [f64; 3],
    pitch_rate: f64,
    normal_accel: f64,
    fling: f64,
) -> [f64; 3] {
    let along = dot(air, e_s);
    let up = [
        air[0] - along * e_s[0],
        air[1] - along * e_s[1],
        air[2] - along * e_s[2],
    ];
    let a = dot(up, e_c);
    let b = -dot(up, n_low);
    let ut = a.hypot(b);
    let mut f = [0.0; 3];
    if ut > 1e-12 {
        let alpha = b.abs().atan2(a.abs());
        let (cl, cd) = coef.at(alpha);
        let uh = [up[0] / ut, up[1] / ut, up[2] / ut];
        // The side the flow pushes the plate towards.
        let sb = if b >= 0.0 { -1.0 } else { 1.0 };
        let ns = [sb * n_low[0], sb * n_low[1], sb * n_low[2]];
        let k = dot(ns, uh);
        let mut l = [ns[0] - k * uh[0], ns[1] - k * uh[1], ns[2] - k * uh[2]];
        let ln = dot(l, l).sqrt();
        if ln > 1e-12 {
            l = [l[0] / ln, l[1] / ln, l[2] / ln];
        } else {
            l = [0.0; 3];
        }
        let qd = 0.5 * rho * ut * ut * c * dr * fling;
        // Rotational circulation (Kramer effect): normal to the chord, towards the upper
        // surface for a nose-up rotation in flow from the leading edge.
        let rot = coef.rotational() * rho * ut * pitch_rate * c * c * dr * a.signum();
        for i in 0..3 {
            f[i] = qd * (cl * l[i] + cd * uh[i]) - rot * n_low[i];
        }
    }
    // Added mass of a flat plate accelerating normal to itself: rho pi c^2 / 4 per unit
    // span (potential flow; Sane & Dickinson 2002, eq. 8).
    let am = -rho * std::f64::consts::FRAC_PI_4 * c * c * dr * normal_accel;
    for i in 0..3 {
        f[i] += am * n_low[i];
    }
    f
}

/// Loads of the right wing (not doubled) at pose `pose`, body velocity `(u, w)`, pitch
/// rate `q`; `feather_amp(r)` is the element's feathering amplitude.
#[allow(clippy::too_many_arguments)]
pub fn wing_loads(
    g: &WingGeometry,
    s: &Stroke,
    coef: &QuasiSteadyCoefficients,
    rho: f64,
    pose: &WingPose,
    u: f64,
    w: f64,
    q: f64,
) -> Loads {
    let [phi, phid, phidd] = pose.flap;
    let (sp, cp) = phi.sin_cos();
    let e_s = [0.0, cp, -sp];
    let e_p = [0.0, sp, cp];
    let n = g.elements.max(1);
    let dr = g.length_m / n as f64;
    let mut out = [0.0; 3];
    for i in 0..n {
        let r = (i as f64 + 0.5) * dr;
        let c = g.chord_m(r);
        let amp = s.feather_root_rad + (s.feather_tip_rad - s.feather_root_rad) * r / g.length_m;
        let psi = amp * pose.feather_unit[0];
        let psid = amp * pose.feather_unit[1];
        let psidd = amp * pose.feather_unit[2];
        let (ss, cs) = psi.sin_cos();
        let e_c = [-cs, ss * e_p[1], ss * e_p[2]];
        let n_low = [ss, cs * e_p[1], cs * e_p[2]];
        // Quarter-chord point.
        let p = [
            g.hinge_m[0] + r * e_s[0] + 0.25 * c * e_c[0],
            r * e_s[1] + 0.25 * c * e_c[1],
            g.hinge_m[1] + r * e_s[2] + 0.25 * c * e_c[2],
        ];
        let vb = body_point_velocity(u, w, q, p);
        // The spar moves along -e_p when flapping up.
        let v = [
            vb[0] - r * phid * e_p[0],
            vb[1] - r * phid * e_p[1],
            vb[2] - r * phid * e_p[2],
        ];
        let air = [-v[0], -v[1], -v[2]];
        // Normal velocity of the mid-chord relative to the body: -r phid cos(psi) +
        // (c/2) psid; its rate is the normal acceleration of the added-mass term.
        let an = -r * phidd * cs + r * phid * psid * ss + 0.5 * c * psidd;
        let f = section_force(
            coef,
            rho,
            c,
            dr,
            air,
            e_s,
            e_c,
            n_low,
            psid + q * cp,
            an,
            pose.fling,
        );
        out[0] += f[0];
        out[1] += f[2];
        out[2] += p[2] * f[0] - p[0] * f[2];
    }
    out
}

/// Yaw moment (N m, nose-right positive about +z) of both wings at body velocity
/// `(u, w)`, pitch rate `q` and yaw rate `r`: each wing computed in full 3-D (the
/// left one mirrored), so the asymmetry the yaw rate puts between them is resolved.
#[allow(clippy::too_many_arguments)]
pub fn wings_yaw_moment(
    g: &WingGeometry,
    s: &Stroke,
    coef: &QuasiSteadyCoefficients,
    rho: f64,
    pose: &WingPose,
    u: f64,
    w: f64,
    q: f64,
    r: f64,
) -> f64 {
    let [phi, phid, phidd] = pose.flap;
    let (sp, cp) = phi.sin_cos();
    let n = g.elements.max(1);
    let dr = g.length_m / n as f64;
    let mut yaw = 0.0;
    for side in [1.0, -1.0] {
        let e_s = [0.0, side * cp, -sp];
        let e_p = [0.0, side * sp, cp];
        // Positive feathering (leading edge up) turns about e_s on the right wing and
        // about its mirror image on the left.
        let axis = [0.0, cp, -side * sp];
        let body_rate = q * axis[1] + r * axis[2];
        for i in 0..n {
            let rr = (i as f64 + 0.5) * dr;
            let c = g.chord_m(rr);
            let amp =
                s.feather_root_rad + (s.feather_tip_rad - s.feather_root_rad) * rr / g.length_m;
            let psi = amp * pose.feather_unit[0];
            let psid = amp * pose.feather_unit[1];
            let psidd = amp * pose.feather_unit[2];
            let (ss, cs) = psi.sin_cos();
            let e_c = [-cs, ss * e_p[1], ss * e_p[2]];
            let n_low = [ss, cs * e_p[1], cs * e_p[2]];
            let p = [
                g.hinge_m[0] + rr * e_s[0] + 0.25 * c * e_c[0],
                rr * e_s[1] + 0.25 * c * e_c[1],
                g.hinge_m[1] + rr * e_s[2] + 0.25 * c * e_c[2],
            ];
            // omega x p with omega = (0, q, r).
            let vb = [u + q * p[2] - r * p[1], r * p[0], w - q * p[0]];
            let air = [
                -(vb[0] - rr * phid * e_p[0]),
                -(vb[1] - rr * phid * e_p[1]),
                -(vb[2] - rr * phid * e_p[2]),
            ];
            let an = -rr * phidd * cs + rr * phid * psid * ss + 0.5 * c * psidd;
            let f = section_force(
                coef,
                rho,
                c,
                dr,
                air,
                e_s,
                e_c,
                n_low,
                psid + body_rate,
                an,
                pose.fling,
            );
            yaw += p[0] * f[1] - p[1] * f[0];
        }
    }
    yaw
}

/// Loads of a plate with the body moving at `(u, w, q)` through air that moves at
/// `wake` (body axes, m/s) at the plate.
pub fn plate_loads(
    pl: &Plate,
    coef: &QuasiSteadyCoefficients,
    rho: f64,
    u: f64,
    w: f64,
    q: f64,
    wake: [f64; 2],
) -> Loads {
    let (si, ci) = pl.incidence_rad.sin_cos();
    let e_s = [0.0, 1.0, 0.0];
    let e_c = [-ci, 0.0, si];
    let n_low = [si, 0.0, ci];
    let p = [pl.centre_m[0], 0.0, pl.centre_m[1]];
    let vb = body_point_velocity(u, w, q, p);
    let air = [wake[0] - vb[0], 0.0, wake[1] - vb[2]];
    let f = section_force(
        coef,
        rho,
        pl.chord_m,
        pl.area_m2 / pl.chord_m,
        air,
        e_s,
        e_c,
        n_low,
        q,
        0.0,
        1.0,
    );
    [f[0], f[2], p[2] * f[0] - p[0] * f[2]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn val_fits_peak_where_dickinson_1999_reports() {
        let c = QuasiSteadyCoefficients::default();
        let (cl45, _) = c.at(45f64.to_radians());
        let (_, cd90) = c.at(90f64.to_radians());
        assert!((cl45 - 1.8).abs() < 0.05, "{cl45}");
        assert!((cd90 - 3.4).abs() < 0.1, "{cd90}");
    }
}
