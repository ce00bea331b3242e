//! Reference data the models are judged against: the free-flight equilibria.
/// A row of the free-flight reference table.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FreeFlightPoint {
    /// Duty cycle, percent.
    pub duty_pct: f64,
    /// Mean airspeed in steady flight, m/s.
    pub airspeed_mps: f64,
    /// Mean angle of attack, rad.
    pub aoa_rad: f64,
    /// Mean pitch, rad.
    pub pitch_rad: f64,
}
