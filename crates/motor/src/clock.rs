//! The host's monotonic clock as a [`hal::Clock`]: the driver stamps arrivals
//! and measures its timeouts through it, so the loop, the camera and the
//! motor board can share one time base (one epoch) and tests can pass their
//! own.

use hal::Clock;
use std::time::Instant;

/// Seconds since an epoch `Instant`, never going backwards.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MonotonicClock {
    epoch: Instant,
}

impl MonotonicClock {
    /// A clock whose zero is now.
    pub fn new() -> Self {
        Self {
            epoch: Instant::now(),
        }
    }

    /// A clock whose zero is `epoch` (share it with the other devices of a run).
    pub fn with_epoch(epoch: Instant) -> Self {
        Self { epoch }
    }
}

impl Default for MonotonicClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for MonotonicClock {
    fn now_s(&self) -> f64 {
        self.epoch.elapsed().as_secs_f64()
    }
}
