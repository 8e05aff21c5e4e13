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
    /// A detector parameter is out of range.
    #[error("tracker: detector: {0}")]
    Detector(String),
    /// The camera or the drive failed.
    #[error(transparent)]
    Hal(#[from] hal::HalError),
}
