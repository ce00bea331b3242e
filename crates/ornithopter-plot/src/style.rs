//! The figures' look: line patterns, markers and colours of models, controllers and
//! families of curves.

use plotters::style::RGBColor;

use super::{Line, Look, Marker};

/// The style table: one look per model, controller and kind of curve, used by every
/// figure so that, say, the calibrated model is the same green line with diamonds
/// wherever it appears. Colours are from the Okabe-Ito palette (distinct for
/// colour-blind readers); line pattern and marker shape differ too, so curves stay
/// apart in greyscale and where they coincide.
pub mod looks {
    use super::Line;
    use super::Look;
    use super::Marker;
    use plotters::style::RGBColor;

    const BLACK: RGBColor = RGBColor(0, 0, 0);
    const ORANGE: RGBColor = RGBColor(230, 159, 0);
    const SKY: RGBColor = RGBColor(86, 180, 233);
    const GREEN: RGBColor = RGBColor(0, 158, 115);
    const BLUE: RGBColor = RGBColor(0, 114, 178);
    const VERMILLION: RGBColor = RGBColor(213, 94, 0);
    const PURPLE: RGBColor = RGBColor(204, 121, 167);
    const GREY: RGBColor = RGBColor(110, 110, 110);

    /// Free flight (motion capture or the free-flight table): the reference, black circles.
    pub const FREE_FLIGHT: Look = Look::new(BLACK, Line::Solid, Marker::Circle);
    /// Single free flights, one hollow marker each (the table is their mean).
    pub const SINGLE_FLIGHTS: Look = Look {
        marker_size: 5,
        ..Look::new(BLACK, Line::None, Marker::HollowCircle)
    };
    /// Simulation with the uncorrected tunnel tables.
    pub const UNCORRECTED: Look = Look::new(VERMILLION, Line::Dotted, Marker::Triangle);
    /// Simulation with the report's two corrections.
    pub const REPORT_CORRECTED: Look = Look::new(BLUE, Line::Dashed, Marker::Square);
    /// Simulation with the calibrated correction.
    pub const CALIBRATED: Look = Look::new(GREEN, Line::Solid, Marker::Diamond);
    /// The calibrated correction fitted without the duty cycle it is checked at (held
    /// out): dashed, with large hollow circles around the calibrated model's diamonds,
    /// as the two nearly coincide.
    pub const HELD_OUT: Look = Look {
        marker_size: 7,
        ..Look::new(SKY, Line::Dashed, Marker::HollowCircle)
    };
    /// A resolved (wing-beat) time history of the blade-element truth: thin, so the
    /// beat's ripple does not bury a model drawn over it.
    pub const TRUTH_HISTORY: Look = Look {
        width: 1,
        ..Look::new(BLACK, Line::Solid, Marker::None)
    };

    /// PID controller.
    pub const PID: Look = Look::new(ORANGE, Line::Solid, Marker::None);
    /// LQR controller: wide, so the MPC drawn over it stays visible where they coincide.
    pub const LQR: Look = Look {
        width: 4,
        ..Look::new(SKY, Line::Solid, Marker::None)
    };
    /// MPC controller: dashed with sparse hollow markers, over the LQR.
    pub const MPC: Look = Look {
        marker_every: 25,
        ..Look::new(PURPLE, Line::Dashed, Marker::HollowCircle)
    };
    /// A set-point or reference value.
    pub const SET_POINT: Look = Look::new(GREY, Line::Dotted, Marker::None);

    /// A successful flight, its launch point marked.
    pub const SUCCESS: Look = Look {
        marker_every: 0,
        ..Look::new(GREEN, Line::Solid, Marker::Circle)
    };
    /// A failed flight, its launch point marked with a cross.
    pub const FAILURE: Look = Look {
        marker_every: 0,
        ..Look::new(VERMILLION, Line::Dashed, Marker::Cross)
    };
    /// Edges of the camera's field of view.
    pub const FIELD_OF_VIEW: Look = Look::new(GREY, Line::Dashed, Marker::None);
    /// The window, its edges marked.
    pub const WINDOW: Look = Look {
        width: 4,
        ..Look::new(BLUE, Line::Solid, Marker::Square)
    };
    /// Room walls.
    pub const WALLS: Look = Look {
        width: 1,
        ..Look::new(BLACK, Line::Solid, Marker::None)
    };
    /// A highlighted region (the launch region of Figure 4.2 on the map of Figure 4.5).
    pub const REGION: Look = Look::new(BLACK, Line::Solid, Marker::None);

    /// Start cells from which the closed loop reaches the window.
    pub const FEASIBLE: Look = Look::new(GREEN, Line::None, Marker::Square);
    /// Start cells ruled out by geometry (and by simulation).
    pub const GEOMETRIC_INFEASIBLE: Look =
        Look::new(RGBColor(170, 170, 170), Line::None, Marker::Square);
    /// Start cells geometrically feasible but failed in simulation.
    pub const SIMULATION_INFEASIBLE: Look = Look::new(VERMILLION, Line::None, Marker::Square);

    /// A measured signal shown as light, hollow points so a fit over it stays visible.
    pub const MEASURED: Look = Look {
        marker_size: 3,
        ..Look::new(RGBColor(150, 150, 150), Line::None, Marker::HollowCircle)
    };
    /// A model fitted to measurements.
    pub const FITTED: Look = Look::new(VERMILLION, Line::Solid, Marker::None);
    /// A reference input (e.g. the commanded heading).
    pub const REFERENCE: Look = Look::new(BLACK, Line::Solid, Marker::None);
    /// A marker line in time (e.g. the end of the launch transient).
    pub const EVENT: Look = Look {
        width: 1,
        ..Look::new(BLACK, Line::Dashed, Marker::None)
    };
    /// Shaded bands where no equilibrium exists or is claimed.
    pub const NO_EQUILIBRIUM: Look = Look::new(RGBColor(150, 150, 150), Line::None, Marker::None);
}

/// Members of a family of curves with looks of their own (see [`family_look`]).
pub const FAMILY_SIZE: usize = 7;

/// Pixels between the markers of a family member along its curve.
const FAMILY_MARKER_GAP_PX: u32 = 84;

/// Look of member `i` of a family of curves (e.g. one flight per duty cycle): one of
/// seven Okabe-Ito colours (its yellow left out, being faint on white), each with its
/// own pairing of line pattern and marker shape, so any two members differ in colour
/// and in line or marker (the closest two colours in both), also in greyscale. Markers sit every 84 px along each curve,
/// each member's 12 px further in than the one before, so where curves coincide their
/// markers alternate instead of hiding each other. Members from [`FAMILY_SIZE`] on
/// repeat the looks.
pub fn family_look(i: usize) -> Look {
    // (colour, line, marker): members sharing a line pattern or a marker shape differ in
    // the other, and the two closest colours (orange and vermillion) in both.
    const FAMILY: [(RGBColor, Line, Marker); FAMILY_SIZE] = [
        (RGBColor(0, 0, 0), Line::Solid, Marker::Circle),
        (RGBColor(230, 159, 0), Line::Dashed, Marker::Square),
        (RGBColor(86, 180, 233), Line::Dotted, Marker::Triangle),
        (RGBColor(0, 158, 115), Line::LongDashed, Marker::Diamond),
        (RGBColor(0, 114, 178), Line::Solid, Marker::Cross),
        (RGBColor(213, 94, 0), Line::LongDashed, Marker::Triangle),
        (RGBColor(204, 121, 167), Line::Dotted, Marker::HollowCircle),
    ];
    let k = i % FAMILY_SIZE;
    let (colour, line, marker) = FAMILY[k];
    Look {
        marker_gap_px: FAMILY_MARKER_GAP_PX,
        marker_phase_px: 6 + 12 * k as u32,
        ..Look::new(colour, line, marker)
    }
}

/// `s` with its first letter capital: a name from the library ("open loop") as a legend
/// entry, under the figures' one rule that every title, axis label and legend entry
/// starts with a capital (or a symbol, as "x [m]").
pub fn sentence_case(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_uppercase().chain(c).collect(),
        None => String::new(),
    }
}
