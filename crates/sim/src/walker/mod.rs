//! Walker models: how the simulated animal moves on the ground.
//!
//! Every model is driven by simulated time through [`WalkerModel::advance_to`]
//! and draws its randomness from its own seeded stream, so a run is
//! reproducible from its seed. Positions are ground metres, headings radians
//! (REP-103), the reference point the centroid of the drawn body.

use geometry::Vec2;

/// Where the walker is and which way it faces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WalkerState {
    pub time_s: f64,
    pub position: Vec2,
    pub heading_rad: f64,
    /// False while the walker pauses (or, for the virtual walker, only turns).
    pub moving: bool,
}

/// A walker moving through simulated time.
pub trait WalkerModel: Send {
    /// The state at the current time.
    fn state(&self) -> WalkerState;
    /// Advances to `time_s` (no-op if `time_s` is not later than now).
    fn advance_to(&mut self, time_s: f64);
}
