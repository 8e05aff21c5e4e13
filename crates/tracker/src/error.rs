//! Errors of the real-time loop.

use thiserror::Error;

#[derive(Debug, Error)]
pub enum TrackerError {
    /// A tracker parameter is out of range.
    #[error("tracker: {field} = {value} is invalid: {reason}")]
    InvalidParameter {
        field: &'static str,
        value: f64,
        reason: String,
    },
    /// A detector or acquisition parameter is out of range.
    #[error("tracker: {0}")]
    Vision(#[from] vision::VisionError),
    /// A controller or limit parameter is out of range.
    #[error("tracker: {0}")]
    Robot(#[from] robot::RobotError),
    /// A frame the tracker cannot read (wrong size for its buffer).
    #[error("tracker: frame {frame}: {message}")]
    BadFrame { frame: u64, message: String },
    /// The camera or the drive failed.
    #[error(transparent)]
    Hal(#[from] hal::HalError),
}
